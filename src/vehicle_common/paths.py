"""Where a package's data folders are: a checkout's own, or the installed data package's."""

from __future__ import annotations

import importlib
from pathlib import Path

__all__ = ["data_folder"]


def data_folder(module_file: str, checkout_folder: str, package: str) -> Path:
    """``checkout_folder`` beside ``src/`` when ``module_file`` is a checkout's (an editable
    install, or another tree's ``src`` on ``sys.path``), else the installed data package
    ``package``'s folder."""
    here = Path(module_file).resolve()
    checkout = here.parents[2] / checkout_folder
    if here.parents[1].name == "src" and checkout.is_dir():
        return checkout
    return Path(importlib.import_module(package).__file__).resolve().parent
