# libFuzzer targets for the loaders (configure with clang and -DRTB_FUZZ=ON; scripts/fuzz.sh does).
foreach(t geo_loader obj_loader scene_json image_reader ray_trace)
  add_executable(${t}_fuzz ${t}_fuzz.cpp)
  target_link_libraries(${t}_fuzz PRIVATE rtb_common)
  target_compile_options(${t}_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_options(${t}_fuzz PRIVATE -fsanitize=fuzzer)
endforeach()
add_executable(rtb_fuzz_seeds fuzz_seeds.cpp)
target_link_libraries(rtb_fuzz_seeds PRIVATE rtb_common)
