"""Parameter sweeps: many runs of one or more scenarios, dispatched with dask.distributed."""
