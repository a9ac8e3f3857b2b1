# vulkan_bench: GPU render time (timestamp queries, Google Benchmark manual time), Mrays/s with and
# without ray counters, and BLAS/TLAS build time against triangle count.
add_executable(vulkan_bench ${CMAKE_CURRENT_LIST_DIR}/vulkan_bench.cpp)
target_link_libraries(vulkan_bench PRIVATE rtb_vulkan benchmark::benchmark)
