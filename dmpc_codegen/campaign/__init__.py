"""Campaigns: many randomized landings from one spec, run on any ``concurrent.futures`` executor.

The pipeline, one module per stage::

    spec.yaml ──► spec (validated) ──► draws (SeedSequence per draw, paired across algorithms
                                        and the compared key's values)
              ──► runner (process pool | dask.distributed) ──► worker: simulate() per run
              ──► store (one fsync'd JSON per run ──► results.parquet) ──► report (rates, CIs)
"""
