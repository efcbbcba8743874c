# The checks of .ci/run, before each commit: `pip install pre-commit && pre-commit install`.
# Local hooks: their tools come from PyPI at the versions pinned here (the lint extra of
# pyproject.toml asks for the same).
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check (lint)
        entry: ruff check --force-exclude
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, pyi]
        exclude: ^python/utube/_core\.pyi$
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check --force-exclude
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, pyi]
        exclude: ^python/utube/_core\.pyi$
      - id: clang-format
        name: clang-format (C++)
        entry: clang-format --dry-run -Werror
        language: python
        additional_dependencies: ["clang-format==23.1.5"]
        types_or: [c++, c]
