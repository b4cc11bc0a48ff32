# Limits of one `potential-field predict` call (its --k and the agents of its --tracks file), so that
# one call stays under 2 GB of memory whatever it is given (BENCHMARKS.md: peak memory of predict).
max_k: 100                         # samples per agent (--k); the benchmarks use K = 20
max_agents: 10000                  # distinct agent ids in the --tracks file
