# The same checks as `make lint` (and the first half of `make test`): pip install pre-commit && pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy (the package)
        entry: mypy
        language: system
        pass_filenames: false
        args: [mompo_sb3, envs, teachers]
