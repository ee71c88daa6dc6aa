# pre-commit install   (once per clone; then every commit runs these on the files it changes)
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format
        language: system
        types: [python]
      - id: mypy
        name: mypy (spap, pipelines)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false
