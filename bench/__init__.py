"""The benchmarks, run from the repository root as ``python -m bench.NAME`` (bench/README.md).

Each one imports its helpers from :mod:`bench._common` and prints one JSON object as its last line.
"""
