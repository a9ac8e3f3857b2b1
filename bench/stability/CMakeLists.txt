# rtbench-stability: numerical stability at the extremes (needs the harness's engine registry).
add_executable(rtbench-stability stability.cpp)
target_link_libraries(rtbench-stability PRIVATE rtb_bench_core CLI11::CLI11)
