# bench/: what measures the engines, one folder per product: harness/ (rtbench, the sweep harness),
# lock/ (the behaviour lock), micro/ (micro-benchmarks and ceilings), stability/ (rtbench-stability);
# and rt-compare (tools/compare/), which the harness's tests run.
# Every executable lands in build/bench/, where the scripts and docs name them.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

add_subdirectory(harness)
add_subdirectory(lock)
add_subdirectory(micro)
add_subdirectory(stability)
add_subdirectory(${PROJECT_SOURCE_DIR}/tools/compare ${CMAKE_CURRENT_BINARY_DIR}/compare)
