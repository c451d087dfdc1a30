# Benchmarks: built with the host preset, run by `make bench` (tests/bench/bench.py).
add_executable(bench_cost bench_cost.c)
target_link_libraries(bench_cost PRIVATE qtrack_core)
add_executable(bench_tait bench_tait.c)
target_link_libraries(bench_tait PRIVATE qtrack_host)
add_executable(bench_qvol bench_qvol.c)
target_link_libraries(bench_qvol PRIVATE qtrack_sim)
add_executable(bench_fusion bench_fusion.c)
target_link_libraries(bench_fusion PRIVATE qtrack_sim)
