# File formats that know the estimator: readings and poses CSV, the estimate
# pipeline behind wirepose_estimate.
wirepose_add_library(io DEPS wirepose::estimator)
