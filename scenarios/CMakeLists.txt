add_library(umbra_scenarios
  src/scenario.cpp
  src/outputs.cpp
  src/png.cpp
  src/internal/font.cpp
  src/internal/canvas.cpp
  src/scene_build.cpp
  src/adapters.cpp
  src/objects.cpp        # canonical scenes: flat / no terrain, [[objects]]
  src/gnss_plots.cpp
  src/gnss_scene.cpp
  src/gnss_receiver.cpp
  src/study.cpp
  src/study_outputs.cpp
  src/run.cpp
  src/run_results.cpp
)
add_library(umbra::scenarios ALIAS umbra_scenarios)
target_include_directories(umbra_scenarios PUBLIC include PRIVATE src)
target_link_libraries(umbra_scenarios PUBLIC umbra::modeling umbra::raytrace
  PRIVATE tomlplusplus::tomlplusplus GDAL::GDAL TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json umbra::warnings)
