"""The version of tandem (one home; the facade and the results folders read it)."""

__version__ = "0.1.0"
