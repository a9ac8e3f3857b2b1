add_library(rtb_embree embree_device.cpp embree_intersector.cpp embree_packets.cpp embree_engine.cpp)
target_include_directories(rtb_embree PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(rtb_embree PUBLIC rtb_integrator embree PRIVATE TBB::tbb)

add_executable(rt-embree rt_embree.cpp)
target_link_libraries(rt-embree PRIVATE rtb_embree CLI11::CLI11)

rtb_add_test(rtb_embree_test SOURCES embree_engine_test.cpp embree_packets_test.cpp embree_trace_pixel_test.cpp
             rt_embree_estimate_test.cpp LIBS rtb_embree rtb_naive rtb_test_support TBB::tbb COST 50)
if(TARGET rtb_embree_test)
  target_compile_definitions(rtb_embree_test PRIVATE RTB_EMBREE_BIN="$<TARGET_FILE:rt-embree>")
  add_dependencies(rtb_embree_test rt-embree)
endif()
