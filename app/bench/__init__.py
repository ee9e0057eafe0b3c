"""Benchmarks, one module per `romeo-maze bench NAME`; each has `run(quick: bool) -> dict`."""
