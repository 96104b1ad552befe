# Benchmarks: programs run by `make bench` (bench/run.sh), never by ctest.
