add_library(rtb_common
  src/error.cpp
  src/files.cpp
  src/scene.cpp
  src/builtin_scenes.cpp
  src/geo_loader.cpp
  src/obj_loader.cpp
  src/mesh_writers.cpp
  src/scene_json.cpp
  src/image.cpp
  src/metrics.cpp
  src/cli.cpp
  src/ray_record.cpp
  src/cli_estimate.cpp
  src/cost_estimate.cpp
  src/progress_report.cpp
  src/interrupt.cpp
)
target_include_directories(rtb_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rtb_common
  PUBLIC glm::glm
  PRIVATE nlohmann_json::nlohmann_json CLI11::CLI11)
if(RTB_WITH_OIIO)
  target_link_libraries(rtb_common PRIVATE OpenImageIO::OpenImageIO)
  target_compile_definitions(rtb_common PRIVATE RTB_WITH_OIIO=1)
endif()

rtb_add_test(rtb_common_test
  SOURCES src/shading_test.cpp src/shading_stability_test.cpp src/scene_test.cpp src/loaders_test.cpp src/image_test.cpp
          src/metrics_test.cpp src/cli_test.cpp src/ray_record_test.cpp src/cost_estimate_test.cpp
          src/progress_report_test.cpp
  LIBS rtb_common nlohmann_json::nlohmann_json $<$<BOOL:${RTB_WITH_OIIO}>:OpenImageIO::OpenImageIO>)
if(RTB_WITH_TESTS AND RTB_WITH_OIIO)
  target_compile_definitions(rtb_common_test PRIVATE RTB_WITH_OIIO=1)
endif()

if(RTB_FUZZ)
  add_subdirectory(fuzz)
endif()
