# bench/: the rtbench sweep harness and the micro-benchmarks (Google Benchmark).
# Sections are owned by the piece they measure; keep each self-contained.

# --- harness (rtbench) ---
include(${CMAKE_CURRENT_SOURCE_DIR}/harness.cmake)

# --- engine benchmarks (naive vs embree, tessellation scaling) ---
include(${CMAKE_CURRENT_SOURCE_DIR}/engines.cmake)

# --- GPU benchmarks ---
if(RTB_WITH_VULKAN)
  include(${CMAKE_CURRENT_SOURCE_DIR}/vulkan.cmake)
endif()

# --- tools (rt-compare, rtbench-stability) ---
include(${CMAKE_CURRENT_SOURCE_DIR}/tools.cmake)
