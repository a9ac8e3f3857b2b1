add_library(rtb_naive naive_engine.cpp naive_reference.cpp)
target_include_directories(rtb_naive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(rtb_naive PUBLIC rtb_integrator Threads::Threads)

# The cached naive references of the tests (naive_reference.h) are keyed by a hash of the code
# that produces them; configure again whenever any of it changes.
file(GLOB _rtb_ref_sources CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/common/shading/*.h ${PROJECT_SOURCE_DIR}/common/include/rtb/*.h
  ${PROJECT_SOURCE_DIR}/common/src/builtin_scenes.cpp ${PROJECT_SOURCE_DIR}/common/src/scene.cpp
  ${PROJECT_SOURCE_DIR}/cpu_tracer/integrator.h ${PROJECT_SOURCE_DIR}/cpu_tracer/sample_passes.h
  ${PROJECT_SOURCE_DIR}/cpu_tracer/tile_scheduler.h ${CMAKE_CURRENT_SOURCE_DIR}/naive_intersector.h)
rtb_source_hash(_rtb_ref_hash ${_rtb_ref_sources})
set_source_files_properties(naive_reference.cpp PROPERTIES COMPILE_DEFINITIONS RTB_REFERENCE_CODE_HASH="${_rtb_ref_hash}")

add_executable(rt-naive rt_naive.cpp)
target_link_libraries(rt-naive PRIVATE rtb_naive CLI11::CLI11)

rtb_add_test(rtb_naive_test SOURCES naive_engine_test.cpp trace_pixel_test.cpp rt_naive_hostile_test.cpp rt_naive_passes_test.cpp rt_naive_outputs_test.cpp
                              rt_naive_image_io_test.cpp naive_intersector_test.cpp ../integrator_test.cpp
                              LIBS rtb_naive nlohmann_json::nlohmann_json)
if(TARGET rtb_naive_test)
  target_compile_definitions(rtb_naive_test PRIVATE RTB_NAIVE_BIN="$<TARGET_FILE:rt-naive>")
  add_dependencies(rtb_naive_test rt-naive)
  if(RTB_WITH_OIIO)
    target_compile_definitions(rtb_naive_test PRIVATE RTB_WITH_OIIO=1)
  endif()
endif()
