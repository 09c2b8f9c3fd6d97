"""Command-line edge: argument parsing, the single error edge (``main``) and one module per
command. Physics modules never import this package."""
