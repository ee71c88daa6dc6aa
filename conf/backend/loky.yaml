# joblib's loky process pool on this machine (default).
defaults:
  - backend_schema

name: loky
chunk_episodes: 25   # [episodes] per task; ours: amortises task overhead, keeps the bar moving
