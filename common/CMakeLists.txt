# Status, file and CSV-table helpers every other module builds on.
wirepose_add_library(common)
