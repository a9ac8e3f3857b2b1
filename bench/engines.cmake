# Engine micro-benchmarks: Mrays/s of the Embree engine vs the naive engine on pen-glass at the same
# settings (1 thread and all threads), and both against the tessellation level (O(n) vs O(log n)).
if(RTB_WITH_EMBREE)
  add_executable(rtb_engines_bench ${CMAKE_CURRENT_LIST_DIR}/engines_bench.cpp)
  target_link_libraries(rtb_engines_bench PRIVATE rtb_embree rtb_naive benchmark::benchmark TBB::tbb)
endif()
