"""docker/slim_venv.py's onnxruntime step: the C API library goes only when nothing in the venv links it."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
from pathlib import Path

import pytest
from deploy_files import DOCKER

spec = importlib.util.spec_from_file_location("slim_venv", DOCKER / "slim_venv.py")
assert spec is not None and spec.loader is not None
slim_venv = importlib.util.module_from_spec(spec)
spec.loader.exec_module(slim_venv)


def _shared_object(path: Path, needs: str | None) -> None:
    """A real ELF shared object at path, linking ``needs`` (DT_NEEDED) when given."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler here to make an ELF shared object")
    src = path.with_suffix(".c")
    src.write_text("int f(void) { return 1; }\n")
    cmd = [cc, "-shared", "-fPIC", "-o", str(path), str(src)]
    if needs is not None:
        # link a stub of that name, so the name lands in DT_NEEDED
        stub = path.parent / needs
        subprocess.run([cc, "-shared", "-fPIC", "-o", str(stub), str(src), f"-Wl,-soname,{needs}"], check=True)
        cmd += ["-Wl,--no-as-needed", str(stub)]
    subprocess.run(cmd, check=True)
    src.unlink()


def _site(tmp: Path) -> Path:
    capi = tmp / "site" / "onnxruntime" / "capi"
    capi.mkdir(parents=True)
    (capi / "libonnxruntime.so.1.32.0").write_bytes(b"\x7fELF" + bytes(4096))
    _shared_object(capi / "onnxruntime_pybind11_state.cpython-311-x86_64-linux-gnu.so", None)
    return tmp / "site"


def test_the_c_api_library_goes_when_nothing_links_it(tmp_path: Path) -> None:
    site = _site(tmp_path)
    assert slim_venv.unlinked_onnxruntime_c_api(site) > 4096
    assert not (site / "onnxruntime" / "capi" / "libonnxruntime.so.1.32.0").exists()
    assert (site / "onnxruntime" / "capi" / "onnxruntime_pybind11_state.cpython-311-x86_64-linux-gnu.so").exists()


def test_the_c_api_library_stays_when_a_library_links_it(tmp_path: Path) -> None:
    site = _site(tmp_path)
    other = site / "someone" / "libuses_ort.so"
    other.parent.mkdir()
    _shared_object(other, "libonnxruntime.so.1")
    assert "libonnxruntime.so.1" in slim_venv.needed(other.read_bytes())
    assert slim_venv.unlinked_onnxruntime_c_api(site) == 0
    assert (site / "onnxruntime" / "capi" / "libonnxruntime.so.1.32.0").exists()
