"""The stored training samples as torch datasets, and the source files of a fold (Lightning-free).

Read by training, evaluation, the prediction figures and the benchmarks alike; it sits above
``fields`` (whose shard store it reads) and below ``models``, so evaluation never imports training.
"""
