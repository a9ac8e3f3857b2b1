# vulkan_bench: GPU render time (timestamp queries, Google Benchmark manual time), Mrays/s with and
# without ray counters, and BLAS/TLAS build time against triangle count.
add_executable(vulkan_bench ${CMAKE_CURRENT_LIST_DIR}/vulkan_bench.cpp)
target_link_libraries(vulkan_bench PRIVATE rtb_vulkan benchmark::benchmark)

# The GPU ceiling: Embree's dumped rays traced on the device with no shading, against the engine.
if(RTB_WITH_EMBREE)
  add_executable(rtb_vulkan_ceiling_bench ${CMAKE_CURRENT_LIST_DIR}/vulkan_ceiling_bench.cpp
                 ${CMAKE_CURRENT_LIST_DIR}/vulkan_ceiling.cpp ${CMAKE_CURRENT_LIST_DIR}/embree_rays.cpp)
  add_dependencies(rtb_vulkan_ceiling_bench rtb_ceiling_shaders)
  target_include_directories(rtb_vulkan_ceiling_bench PRIVATE ${CMAKE_CURRENT_LIST_DIR} ${PROJECT_BINARY_DIR}/gpu_tracer)
  target_link_libraries(rtb_vulkan_ceiling_bench PRIVATE rtb_vulkan rtb_embree benchmark::benchmark Vulkan::Headers)
  target_compile_options(rtb_vulkan_ceiling_bench PRIVATE -Wno-missing-field-initializers)
  # The smoke test: a tiny render on whatever device there is (lavapipe in CI), answers checked
  # against Embree's and no validation message; no timing claim.
  if(RTB_WITH_TESTS)
    add_test(NAME VulkanCeiling.SmokeAnswersMatch
             COMMAND rtb_vulkan_ceiling_bench --width 32 --height 24 --spp 1 --depths 0 --dump-depth 3
                     --scenes pen-glass --check --benchmark_min_time=0.001)
    set_tests_properties(VulkanCeiling.SmokeAnswersMatch PROPERTIES ENVIRONMENT "RTB_VALIDATION=1" COST 5)
  endif()
endif()
