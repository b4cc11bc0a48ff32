# Limits of one `potential-field predict` call (its --k and the agents of its --tracks file), so that
# one call stays under 2 GB of memory whatever it is given (BENCHMARKS.md: peak memory of predict).
max_k: 50                          # samples per agent (--k); 10,000 agents at K = 50 with --plot peak at 1.26 GiB (K = 100: 1.87 GiB)
max_agents: 10000                  # distinct agent ids in the --tracks file
