# One .cpp per command; umbra.cpp only dispatches and reports errors.
add_executable(umbra
  umbra.cpp
  cmd_run.cpp
  cmd_reconstruct.cpp
  cmd_sky.cpp
  cmd_scene.cpp
)
target_link_libraries(umbra PRIVATE umbra::scenarios CLI11::CLI11 nlohmann_json::nlohmann_json umbra::warnings)
