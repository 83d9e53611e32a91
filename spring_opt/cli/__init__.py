"""The command line: a thin click layer over the Python API (main.py), its options and parsing
(options.py, ranges.py, inputs.py), its output (text.py, outputs.py) and the streams it keeps clean
(streams.py)."""
