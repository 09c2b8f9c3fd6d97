"""axlestress application layer: track, contact, irregularities, coupled Exudyn simulation,
post-processing, results I/O and the command line."""

__version__ = "0.1.0"
