# rt-compare: image error measures, idiff's verdicts, and where two ray trees part.
add_executable(rt-compare rt_compare.cpp)
target_link_libraries(rt-compare PRIVATE rtb_common CLI11::CLI11 nlohmann_json::nlohmann_json)

# Its measures and exit codes; --rays and the trace commands it prints, against rt-naive --trace-pixel.
rtb_add_test(rtb_rt_compare_test SOURCES rt_compare_test.cpp rt_compare_rays_test.cpp
             LIBS rtb_common nlohmann_json::nlohmann_json)
if(TARGET rtb_rt_compare_test)
  target_compile_definitions(rtb_rt_compare_test PRIVATE RT_COMPARE_EXE="$<TARGET_FILE:rt-compare>"
                                                         RTB_NAIVE_BIN="$<TARGET_FILE:rt-naive>")
  add_dependencies(rtb_rt_compare_test rt-compare rt-naive)
endif()
# The harness's hostile-input table runs rt-compare too.
if(TARGET rtb_bench_test)
  target_compile_definitions(rtb_bench_test PRIVATE RT_COMPARE_EXE="$<TARGET_FILE:rt-compare>")
  add_dependencies(rtb_bench_test rt-compare)
endif()
