# Benchmarks are scripts (bench/*.sh, bench/*.py) driving demd run; nothing to build yet.
