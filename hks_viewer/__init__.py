"""hks-viewer: an interactive explorer of the Heat Kernel Signature (Sun, Ovsjanikov & Guibas 2009)."""

__version__ = "0.1.0"
