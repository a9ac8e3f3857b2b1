add_library(rtb_common
  src/error.cpp
  src/files.cpp
  src/host.cpp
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
  src/provenance.cpp
  src/engine_registry.cpp
  src/flip.cpp
)
# The commit written into images (rtb/provenance.h): regenerated at every build, rewritten only when
# it changes (cmake/git_commit.cmake). The one such header: rtbench's manifest reads builtFromCommit() too.
set(_rtb_common_generated ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_target(rtb_common_git_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${_rtb_common_generated}/rtb_git_commit.h
          -P ${PROJECT_SOURCE_DIR}/cmake/git_commit.cmake
  BYPRODUCTS ${_rtb_common_generated}/rtb_git_commit.h
  VERBATIM)
add_dependencies(rtb_common rtb_common_git_commit)
target_include_directories(rtb_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${_rtb_common_generated})
target_link_libraries(rtb_common
  PUBLIC glm::glm
  PRIVATE nlohmann_json::nlohmann_json CLI11::CLI11)
if(RTB_WITH_OIIO)
  # OpenImageIO lives in a module loaded on first use (src/oiio_plugin.h says why), never linked
  # into rtb_common. Built into build/lib; that path is compiled in as the last place to look.
  add_library(rtb_oiio MODULE src/oiio_plugin.cpp)
  target_include_directories(rtb_oiio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(rtb_oiio PRIVATE OpenImageIO::OpenImageIO glm::glm)
  set_target_properties(rtb_oiio PROPERTIES CXX_VISIBILITY_PRESET hidden LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
  add_dependencies(rtb_common rtb_oiio)
  target_link_libraries(rtb_common PRIVATE ${CMAKE_DL_LIBS})
  target_compile_definitions(rtb_common PRIVATE RTB_WITH_OIIO=1 RTB_OIIO_PLUGIN_PATH="$<TARGET_FILE:rtb_oiio>")
  # Sanitizer builds link the plugin's code in instead: LeakSanitizer's exit-time scan (GCC 12,
  # glibc 2.36) crashes on the dynamic TLS of a dlopen'ed OpenImageIO ("Tracer caught signal 11").
  if(RTB_SANITIZE OR RTB_FUZZ)
    target_sources(rtb_common PRIVATE src/oiio_plugin.cpp)
    target_link_libraries(rtb_common PRIVATE OpenImageIO::OpenImageIO)
    target_compile_definitions(rtb_common PUBLIC RTB_OIIO_LINKED=1)
  endif()
endif()

rtb_add_test(rtb_common_test
  SOURCES src/shading_test.cpp src/shading_stability_test.cpp src/scene_test.cpp src/loaders_test.cpp src/image_test.cpp
          src/metrics_test.cpp src/cli_test.cpp src/ray_record_test.cpp src/cost_estimate_test.cpp
          src/progress_report_test.cpp src/image_metadata_test.cpp src/engine_registry_test.cpp src/flip_test.cpp
  LIBS rtb_common nlohmann_json::nlohmann_json $<$<BOOL:${RTB_WITH_OIIO}>:OpenImageIO::OpenImageIO>)
if(RTB_WITH_TESTS AND RTB_WITH_OIIO)
  target_compile_definitions(rtb_common_test PRIVATE RTB_WITH_OIIO=1)
endif()

if(RTB_FUZZ)
  add_subdirectory(fuzz)
endif()
