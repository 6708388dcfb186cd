from tests import typecheck as typecheck  # the runtime type checker named in pyproject.toml (--jaxtyping-packages)
