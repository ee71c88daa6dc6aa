# Log nowhere: the run directory alone holds the run (python -m pipelines.track run=DIR logs it later).
defaults:
  - tracking_schema

name: none
