# The field daemon's streams: A/D input (libmodbus), PLC server (libmodbus),
# MQTT (libmosquitto), status page (cpp-httplib), logs, and the A/D stand-in.
# Debian's cpp-httplib is a compiled library whose header must see the same
# feature macros it was built with (pkg-config --cflags cpp-httplib).
find_package(PkgConfig REQUIRED)
pkg_check_modules(WIREPOSE_HTTPLIB REQUIRED cpp-httplib)
find_path(WIREPOSE_MODBUS_INCLUDE_DIR modbus/modbus.h REQUIRED)
find_library(WIREPOSE_MODBUS_LIBRARY modbus REQUIRED)
find_path(WIREPOSE_MOSQUITTO_INCLUDE_DIR mosquitto.h REQUIRED)
find_library(WIREPOSE_MOSQUITTO_LIBRARY mosquitto REQUIRED)
find_library(WIREPOSE_HTTPLIB_LIBRARY cpp-httplib REQUIRED)
wirepose_add_library(field
  DEPS wirepose::io wirepose::simulator
  PRIVATE_DEPS nlohmann_json::nlohmann_json ${WIREPOSE_MODBUS_LIBRARY}
               ${WIREPOSE_MOSQUITTO_LIBRARY} ${WIREPOSE_HTTPLIB_LIBRARY})
target_include_directories(field PRIVATE ${WIREPOSE_MODBUS_INCLUDE_DIR}
                                         ${WIREPOSE_MOSQUITTO_INCLUDE_DIR})
target_compile_options(field PRIVATE ${WIREPOSE_HTTPLIB_CFLAGS_OTHER})
