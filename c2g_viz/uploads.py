"""Checks on user uploads: size cap, extension whitelist, a content sniff; the user's file name is never a path."""

from __future__ import annotations

import dataclasses
import re
import struct
import tempfile
import warnings
from pathlib import Path

from c2g_core.geometry import ObjectLoadError, ObjectMesh, load_object
from c2g_core.geometry.objects import require_hand_scale

UPLOAD_TYPES = (".obj", ".ply", ".stl", ".glb")


class UploadError(ValueError):
    """An upload the viewer refuses (the message is shown to the user)."""


def safe_display_name(filename: str) -> str:
    """A short label from the uploaded file's stem (letters, digits, ``-_.`` only)."""
    stem = Path(filename.replace("\\", "/")).name.rsplit(".", 1)[0]
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", stem)[:40].strip("._") or "upload"


def _sniff(ext: str, content: bytes) -> bool:
    head = content[:65536]
    if ext == ".ply":
        return head.startswith(b"ply")
    if ext == ".glb":
        return head.startswith(b"glTF")
    if ext == ".stl":
        if len(content) >= 84 and 84 + 50 * struct.unpack("<I", content[80:84])[0] == len(content):
            return True  # binary STL
        return head.lstrip().lower().startswith(b"solid") and b"facet" in head.lower()
    if ext == ".obj":
        if b"\x00" in head:
            return False
        lines = head.splitlines()
        return any(ln.lstrip().startswith(b"v ") for ln in lines) and (
            any(ln.lstrip().startswith(b"f ") for ln in lines) or len(content) > len(head)
        )
    return False


UPLOAD_UNITS = ("auto", "m", "cm", "mm")
"""Choices of the "Units" of "Load object": auto reads metres and refuses sizes outside 1 cm … 1 m with a hint."""


def load_uploaded_object(
    filename: str, content: bytes, *, max_bytes: int, num_points: int, units: str = "auto"
) -> tuple[ObjectMesh, list[str]]:
    """Validate an upload and load it as an object.

    The bytes go to a fresh temporary directory under a fixed name (``upload<ext>``); only the extension is
    taken from ``filename``.

    Returns:
        The object (named after the sanitised file stem) and any warnings raised while loading (e.g. units).

    Raises:
        UploadError: Wrong type, too large, empty, content that does not match the type, or an unreadable mesh.
    """
    ext = Path(filename).suffix.lower()
    if ext not in UPLOAD_TYPES:
        raise UploadError(f"unsupported file type {ext or '(none)'!r}; upload one of {' '.join(UPLOAD_TYPES)}")
    if len(content) == 0:
        raise UploadError("the file is empty")
    if len(content) > max_bytes:
        raise UploadError(f"the file is {len(content) / 1e6:.1f} MB; the limit is {max_bytes / 1e6:.0f} MB")
    if not _sniff(ext, content):
        raise UploadError(f"the content does not look like a {ext} mesh")
    with tempfile.TemporaryDirectory(prefix="c2g-viz-upload-") as tmp:
        path = Path(tmp) / f"upload{ext}"
        path.write_bytes(content)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                obj = load_object(path, units="m" if units == "auto" else units, num_points=num_points)  # type: ignore[arg-type]
                if units == "auto":
                    require_hand_scale(obj, safe_display_name(filename) + ext, how="choose Units {} and load it again")
            except ObjectLoadError as err:
                raise UploadError(str(err).replace(str(path), safe_display_name(filename) + ext)) from err
    obj = dataclasses.replace(obj, name=safe_display_name(filename), source_path=None)
    return obj, [str(w.message).replace(str(path), obj.name + ext) for w in caught]
