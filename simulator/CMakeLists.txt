# Synthetic runs: maneuvers, the IC 9254 error budget, faults.
wirepose_add_library(simulator DEPS wirepose::estimator wirepose::io)
