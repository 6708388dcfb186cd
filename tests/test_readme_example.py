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
    res, checks = scope["res"], scope["checks"]
    assert res.hand_verts.shape == (4, 1610, 3) and res.contact.shape == (4, 2048)
    assert checks.vol_cm3.shape == checks.sd_cm.shape == checks.hold_rate.shape == (4,)
    assert np.all(np.isfinite(checks.sd_cm)) and np.all(checks.vol_cm3 >= 0)
    np.testing.assert_array_equal(checks.success, (checks.vol_cm3 < 5.0) & (checks.sd_cm < 2.0))
    assert checks.gsr_pct == 100 * checks.success.mean() and 0 <= checks.egsr_pct <= 100
