# Mirrors .ci/run: ruff (lint + format) and mypy strict on the package.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types: [python]
      - id: mypy
        name: mypy (strict, src/timbertwin)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
