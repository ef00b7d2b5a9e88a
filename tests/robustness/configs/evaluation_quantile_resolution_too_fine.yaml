# expect: evaluation\.quantile_resolution: must be >= 1e-05, got 1e-09
# A resolution finer than the histograms can hold (48 billion bins per quantity).
schema_version: 1
name: evaluation_quantile_resolution_too_fine
seed: 1
evaluation: {quantile_resolution: 1.0e-9}
