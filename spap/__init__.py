"""spap: reproduction of "Safety-Assured Speculative Planning with Adaptive Prediction"."""

__version__ = "0.3.0.dev0"  # the one version number: the package metadata reads it
