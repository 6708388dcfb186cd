"""The README's Python example runs as written and gives what its comments say."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_pipeline_example_runs() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    example = [b for b in blocks if "GraspEngine.from_pretrained" in b]
    assert len(example) == 1, "the README should hold one pipeline example"
    scope: dict = {}
    exec(compile(example[0], "README.md", "exec"), scope)  # noqa: S102 - our own README
    res, pen, sd, ok = scope["res"], scope["pen"], scope["sd"], scope["ok"]
    assert res.hand_verts.shape == (4, 1610, 3) and res.contact.shape == (4, 2048)
    assert pen.vol_cm3.shape == sd.shape == ok.shape == (4,)
    assert np.all(np.isfinite(sd)) and np.all(pen.vol_cm3 >= 0)
    np.testing.assert_array_equal(ok, (pen.vol_cm3 < 5.0) & (sd < 2.0))
