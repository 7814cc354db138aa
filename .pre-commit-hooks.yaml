# pre-commit hooks of the tricycle workbench (https://pre-commit.com manifest format).
# Documented in docs/ci.md: add this repository to your .pre-commit-config.yaml with the id
# below; `args:` take the options of `tricycle check` (e.g. [--robot, robot.json]).
- id: tricycle-check
  name: tricycle check (stability gate of gain tables)
  description: Gate every staged tricycle-gains/1 table on the stability margins of SPEC 4.4.
  entry: tricycle check --failures-only
  language: python
  types: [json]
  files: (^|/)[^/]*gains[^/]*\.json$
