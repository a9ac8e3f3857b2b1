# Tools around the engines: rt-compare (image error measures) and rtbench-stability (numerical
# stability at the extremes; needs the harness's engine registry, rtb_bench_core).
add_executable(rt-compare ${CMAKE_CURRENT_LIST_DIR}/rt_compare.cpp ${CMAKE_CURRENT_LIST_DIR}/flip.cpp)
target_include_directories(rt-compare PRIVATE ${CMAKE_CURRENT_LIST_DIR})
target_link_libraries(rt-compare PRIVATE rtb_common CLI11::CLI11 nlohmann_json::nlohmann_json)
if(TARGET rtb_bench_test)
  target_compile_definitions(rtb_bench_test PRIVATE RT_COMPARE_EXE="$<TARGET_FILE:rt-compare>")
  add_dependencies(rtb_bench_test rt-compare)
endif()

add_executable(rtbench-stability ${CMAKE_CURRENT_LIST_DIR}/stability.cpp)
target_link_libraries(rtbench-stability PRIVATE rtb_bench_core CLI11::CLI11)

if(RTB_FUZZ)
  foreach(t sweep_file plan_file merge_inputs)
    add_executable(${t}_fuzz ${CMAKE_CURRENT_LIST_DIR}/${t}_fuzz.cpp)
    target_link_libraries(${t}_fuzz PRIVATE rtb_bench_core)
    target_compile_options(${t}_fuzz PRIVATE -fsanitize=fuzzer)
    target_link_options(${t}_fuzz PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# rt-compare --rays and the trace commands it prints, against rt-naive --trace-pixel.
rtb_add_test(rtb_rt_compare_test SOURCES ${CMAKE_CURRENT_LIST_DIR}/rt_compare_rays_test.cpp LIBS rtb_common)
if(TARGET rtb_rt_compare_test)
  target_compile_definitions(rtb_rt_compare_test PRIVATE RT_COMPARE_EXE="$<TARGET_FILE:rt-compare>"
                                                         RTB_NAIVE_BIN="$<TARGET_FILE:rt-naive>")
  add_dependencies(rtb_rt_compare_test rt-compare rt-naive)
endif()
