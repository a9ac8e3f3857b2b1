add_library(rtb_naive naive_engine.cpp)
target_include_directories(rtb_naive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(rtb_naive PUBLIC rtb_integrator Threads::Threads)

add_executable(rt-naive rt_naive.cpp)
target_link_libraries(rt-naive PRIVATE rtb_naive CLI11::CLI11)

rtb_add_test(rtb_naive_test SOURCES naive_engine_test.cpp rt_naive_cli_test.cpp trace_pixel_test.cpp rt_naive_hostile_test.cpp rt_naive_passes_test.cpp rt_naive_outputs_test.cpp
                              rt_naive_image_io_test.cpp naive_intersector_test.cpp ../integrator_test.cpp
                              LIBS rtb_naive rtb_test_support nlohmann_json::nlohmann_json)
if(TARGET rtb_naive_test)
  target_compile_definitions(rtb_naive_test PRIVATE RTB_NAIVE_BIN="$<TARGET_FILE:rt-naive>")
  add_dependencies(rtb_naive_test rt-naive)
  if(RTB_WITH_OIIO)
    target_compile_definitions(rtb_naive_test PRIVATE RTB_WITH_OIIO=1)
  endif()
endif()
