# bench/: the rtbench sweep harness and the micro-benchmarks (Google Benchmark).
# Sections are owned by the piece they measure; keep each self-contained.

# --- harness (rtbench) ---
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/harness.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/harness.cmake)
endif()

# --- engine benchmarks (naive vs embree, tessellation scaling) ---
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/engines.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/engines.cmake)
endif()

# --- GPU benchmarks ---
if(RTB_WITH_VULKAN AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vulkan.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/vulkan.cmake)
endif()

# --- tools (rt-compare, rtbench-stability) ---
include(${CMAKE_CURRENT_SOURCE_DIR}/tools.cmake)
