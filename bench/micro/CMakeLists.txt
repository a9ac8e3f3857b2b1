# Micro-benchmarks and ceilings (Google Benchmark).

# Micro-benchmarks of the shared contract math (engine-specific ones live with their engines).
add_executable(micro_bench micro_bench.cpp)
target_link_libraries(micro_bench PRIVATE rtb_naive benchmark::benchmark)

# Parse and plan time against input size (a sweep of n points, a scene of n materials).
add_executable(rtb_parse_scaling_bench parse_scaling_bench.cpp)
target_link_libraries(rtb_parse_scaling_bench PRIVATE rtb_bench_core benchmark::benchmark)

# Engine micro-benchmarks: Mrays/s of the Embree engine vs the naive engine on pen-glass at the same
# settings (1 thread and all threads), and both against the tessellation level (O(n) vs O(log n)).
if(RTB_WITH_EMBREE)
  add_executable(rtb_engines_bench ${CMAKE_CURRENT_LIST_DIR}/engines_bench.cpp)
  target_link_libraries(rtb_engines_bench PRIVATE rtb_embree rtb_naive benchmark::benchmark TBB::tbb)
endif()

# The ceiling: the engine's own rays traced with no shading by single rays, packets and
# streams, side by side with the engine, single and packet paths.
if(RTB_WITH_EMBREE)
  add_executable(rtb_ceiling_bench ${CMAKE_CURRENT_LIST_DIR}/embree_ceiling_bench.cpp
                 ${CMAKE_CURRENT_LIST_DIR}/embree_rays.cpp ${CMAKE_CURRENT_LIST_DIR}/embree_ray_methods.cpp)
  target_include_directories(rtb_ceiling_bench PRIVATE ${CMAKE_CURRENT_LIST_DIR})
  target_link_libraries(rtb_ceiling_bench PRIVATE rtb_embree benchmark::benchmark TBB::tbb)
endif()

# The GPU ones.
if(RTB_WITH_VULKAN)
  include(${CMAKE_CURRENT_SOURCE_DIR}/vulkan.cmake)
endif()
