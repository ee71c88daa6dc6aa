# joblib's loky process pool on this machine (default).
defaults:
  - backend_schema

name: loky
chunk_episodes: 25   # [episodes] ours: per task; amortises task overhead and keeps the progress bar moving
address: null        # unused by loky (dask only)
connect_timeout_s: 10.0   # [s] ours: dask only, how long to wait for a scheduler at `address` before giving up
no_worker_timeout_s: 60.0  # [s] ours: dask only, how long a sweep waits with no worker at all before it stops (chunks kept)
