# Lint and format checks: before each commit after `pre-commit install`, and in .ci/run.
# Local hooks run the ruff that the test extra pins, so they need no network.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: ruff format --check
        language: system
        types_or: [python, pyi]
