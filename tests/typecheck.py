"""The runtime type checker of the test suite (``--jaxtyping-packages`` in pyproject.toml).

beartype checks every annotated argument and return value of c2g_core and c2g_viz, and jaxtyping the array shapes
and dtypes. An ``int`` is accepted where ``float`` is annotated (PEP 484's numeric tower), as Python callers expect.
"""

from beartype import BeartypeConf, beartype

typechecker = beartype(conf=BeartypeConf(is_pep484_tower=True))
