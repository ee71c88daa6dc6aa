# dask.distributed: a LocalCluster on 127.0.0.1 (n_jobs workers, one thread each), or an existing cluster.
defaults:
  - backend_schema

name: dask
chunk_episodes: 25   # [episodes] ours: per task; amortises task overhead and keeps the progress bar moving
address: null        # tcp://HOST:PORT of a running `dask scheduler`; null starts a LocalCluster on this machine
connect_timeout_s: 10.0   # [s] ours: dask only, how long to wait for a scheduler at `address` before giving up
no_worker_timeout_s: 60.0  # [s] ours: dask only, how long a sweep waits with no worker at all before it stops (chunks kept)
