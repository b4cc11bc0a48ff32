# Many iid samples reduced to K by k-means on their endpoints (the reduction is part of the method).
name: endpoint
candidates: 100
iterations: 10
representative: mean
