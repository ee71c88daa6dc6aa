"""spap: reproduction of "Safety-Assured Speculative Planning with Adaptive Prediction"."""

__version__ = "0.1.0"
