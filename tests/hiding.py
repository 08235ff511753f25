"""The first lines of a Python program in which some packages cannot be imported, for tests that run the service's
code without them in a subprocess (``python -c``): without torch (the serving path), without embreex (the
image)."""

from __future__ import annotations


def hide_imports(*packages: str) -> str:
    """Source that makes every import of ``packages`` (and their submodules) raise ImportError from then on."""
    return f'''import importlib.abc, sys

class _Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {sorted(set(packages))!r}:
            raise ImportError(name + " is hidden from this process")
        return None

sys.meta_path.insert(0, _Hide())
'''
