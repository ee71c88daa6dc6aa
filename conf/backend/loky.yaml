# joblib's loky process pool on this machine (default).
defaults:
  - backend_schema

name: loky
chunk_episodes: 100  # [episodes] ours: per task; each costs the driver a write and a round trip (25: +14 % wall time on 10,000 IDM1 episodes); 100 still moves the bar
address: null        # unused by loky (dask only)
connect_timeout_s: 10.0   # [s] ours: dask only, how long to wait for a scheduler at `address` before giving up
no_worker_timeout_s: 60.0  # [s] ours: dask only, how long a sweep waits with no worker at all before it stops (chunks kept)
tls_ca_file: null     # dask only: the CA of a tls:// scheduler (PEM); with tls_cert_file and tls_key_file (docs/scale.md)
tls_cert_file: null   # dask only: this client's certificate for a tls:// scheduler (PEM)
tls_key_file: null    # dask only: that certificate's private key (PEM)
