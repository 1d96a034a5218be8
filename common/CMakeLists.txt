# Status, file, CSV-table and strict-JSON helpers every other module builds on.
wirepose_add_library(common DEPS nlohmann_json::nlohmann_json)
