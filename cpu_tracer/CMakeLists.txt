# The shared Whitted integrator (header-only template) and the CPU engines built on it.
add_library(rtb_integrator INTERFACE)
target_include_directories(rtb_integrator INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rtb_integrator INTERFACE rtb_common)

add_subdirectory(naive)
add_subdirectory(test)
if(RTB_WITH_EMBREE)
  add_subdirectory(embree)
endif()
