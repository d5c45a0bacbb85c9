"""dask.distributed is the optional extra [distributed]: without it the dask executor says so."""

import sys

import numpy as np
import pytest

from rsea_design.errors import ConfigError
from rsea_design.executor import run_jobs


def test_dask_executor_without_the_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)   # import fails as if missing
    with pytest.raises(ConfigError, match=r"rsea-design\[distributed\]"):
        run_jobs(np.roots, [[1, -3, 2], [1, 0, -1]], executor="dask", max_workers=1)


def test_the_toolkit_imports_without_dask():
    # every module imports with dask blocked (only the dask executor needs it)
    import subprocess

    code = ("import sys, importlib, pkgutil; sys.modules['dask'] = None; "
            "sys.modules['dask.distributed'] = None; import rsea_design; "
            "[importlib.import_module(m.name) for m in "
            "pkgutil.walk_packages(rsea_design.__path__, 'rsea_design.') "
            "if not m.name.endswith('__main__')]; print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "ok"
