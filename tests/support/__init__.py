"""Shared test helpers: test doubles, fake executors, hypothesis strategies.

Importable as ``support`` because ``pythonpath = ["tests"]`` in pyproject.toml's pytest
options puts ``tests/`` on ``sys.path``; a subprocess gets the same path from the
``subprocess_env`` fixture (``tests/conftest.py``). Nothing here is a test module.
"""
