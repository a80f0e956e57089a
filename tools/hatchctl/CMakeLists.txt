# hatchctl: a small blocking client of the JSON socket for people at a shell (README.md here).
# Plain POSIX sockets: no dependency on the daemon's libraries.
add_executable(hatchctl hatchctl.cpp)
target_link_libraries(hatchctl PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)
hatch_set_target_defaults(hatchctl)
install(TARGETS hatchctl RUNTIME DESTINATION bin)
