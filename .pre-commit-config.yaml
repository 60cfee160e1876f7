# The same checks as .ci/run, before every commit: `pre-commit install` once per clone.
# The hooks run the venv's own ruff and mypy (pinned in pyproject's `dev` extra), so a
# hook and CI can never disagree about a finding.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy (tin)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types_or: [python, pyi]
