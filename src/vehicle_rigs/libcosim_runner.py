"""Run an SSP rig under a second, independent co-simulation engine: Open Simulation Platform's
libcosim (``libcosimpy``), for interoperability checks.

libcosim reads the same ``.ssp`` (it applies the SSD's ParameterBindings itself) and steps all
components with its fixed-step algorithm: every component steps in parallel from the values
exchanged at the previous communication point (Jacobi). Our master steps them one after another
in the rig's order (Gauss-Seidel), so under libcosim each connection carries one more step of
delay (5 ms): that, not the FMUs, is the expected difference between the two engines.
"""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path

import numpy as np

__all__ = ["run_with_libcosim", "available"]


def available() -> bool:
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        return False
    return True


def run_with_libcosim(ssp: Path, stop_time: float, step_size: float, signals: dict[str, list[str]]
                      ) -> dict[str, np.ndarray]:
    """Simulate ``ssp`` to ``stop_time`` [s]; return ``time`` and ``component.variable`` series of
    the Real ``signals`` ({component: [variables]})."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    with tempfile.TemporaryDirectory(prefix="libcosim_rig_") as folder:
        with zipfile.ZipFile(ssp) as zf:
            zf.extractall(folder)
        execution = CosimExecution.from_ssp_file(ssp_path=folder, step_size=int(round(step_size * 1e9)))
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        index = {s.name.decode(): s.index for s in execution.slave_infos()}
        refs = {c: {v.name.decode(): v.reference for v in execution.slave_variables(i)} for c, i in index.items()}
        wanted = [(c, [refs[c][n] for n in names], names) for c, names in signals.items()]
        n = int(round(stop_time / step_size))
        data = {f"{c}.{name}": np.empty(n) for c, _, names in wanted for name in names}
        for k in range(n):
            execution.step()
            for c, vr, names in wanted:
                for name, value in zip(names, observer.last_real_values(index[c], vr)):
                    data[f"{c}.{name}"][k] = value
        data["time"] = (np.arange(n) + 1) * step_size
        execution.stop()
        return data
