"""The ``compiled`` backend: a generated embedded C solver, loaded from its folder.

``dmpc-codegen generate`` writes ``generated/<problem>_N<N>/`` with a Python extension around
the C API; this backend checks the folder's ``manifest.json`` against the requested problem,
horizon, QP (config) and solver settings, refuses a mismatch, and then offers exactly the
interpreted backend's interface: ``solve(theta) -> SolveResult``.

The C solver keeps its state in static memory, so one process has one workspace per folder.
Several CompiledSolver objects on the same folder share it safely: each keeps its own solver
state (last primal/dual solution and the adapted step size ρ) and restores it when it takes
over the workspace, so each behaves exactly like its own interpreted OSQP object.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import threading
import time
from pathlib import Path

import numpy as np

from ..codegen.build import extension_path
from ..codegen.folder import default_out_dir, folder_name
from ..codegen.artifacts import check_artifact
from ..codegen.manifest import (FORMAT, check_loadable, generate_command, qp_fingerprint,
                               read_manifest, solver_settings)
from ..codegen.wrapper import templates_hash
from ..config import SolverParams
from ..errors import ArtifactError, ManifestMismatchError
from ..qp import ParametricQP, check_theta
from .base import SolveResult, SolveStatus, make_result
from .osqp_status import osqp_status
from .warm_start import shift_iterate, shifting


class _Workspace:
    """One loaded extension module (= one static C workspace) and who used it last."""

    def __init__(self, module):
        self.module = module
        self.lock = threading.Lock()
        self.owner: object | None = None


INVALID_DATA_FLAG = -2
"""What ``<prefix>solve`` returns for QP data that fail backends/validation.py's rules."""

_LOADED: dict[Path, _Workspace] = {}
_LOADED_LOCK = threading.Lock()


def load_extension(path: Path, module_name: str, repair: str = "`dmpc-codegen generate --force`"
                   ) -> _Workspace:
    """Import the extension at ``path`` once per process (by resolved path)."""
    path = Path(path).resolve()
    with _LOADED_LOCK:
        if path not in _LOADED:
            loader = importlib.machinery.ExtensionFileLoader(module_name, str(path))
            spec = importlib.util.spec_from_file_location(module_name, str(path), loader=loader)
            try:
                module = importlib.util.module_from_spec(spec)
                loader.exec_module(module)
            except ImportError as exc:
                raise ArtifactError(f"{path.parent.parent}: cannot import {path.name} ({exc}); "
                                    f"rebuild it from clean with {repair}") from None
            _LOADED[path] = _Workspace(module)
        return _LOADED[path]


class CompiledSolver:
    """Solves a ParametricQP at θ with its generated C solver, warm-started like OSQP."""

    backend = "compiled"

    def __init__(self, qp: ParametricQP, settings: SolverParams | None = None, *,
                 folder: str | Path | None = None, generated_dir: str | Path | None = None,
                 precision: str | None = None):
        self.qp = qp
        self.settings = settings or SolverParams()
        if folder is None:
            folder = Path(generated_dir or default_out_dir()) / folder_name(qp.name, qp.horizon)
        self.folder = Path(folder)
        manifest = read_manifest(self.folder)
        wanted = {"format": FORMAT, "problem": qp.name, "horizon": int(qp.horizon),
                  "precision": precision or (manifest or {}).get("precision", "double"),
                  "qp_fingerprint": qp_fingerprint(qp),
                  "solver_settings": solver_settings(self.settings),
                  "versions": {"templates": templates_hash()}}
        check_loadable(self.folder, manifest, wanted)
        self.manifest = manifest
        path = extension_path(self.folder, manifest["python_module"])
        # Size and SHA-256 as recorded at build time: never import a truncated or foreign file.
        repair = generate_command(self.folder, wanted, force=True)
        check_artifact(self.folder, manifest, path, repair)
        self._workspace = load_extension(path, manifest["python_module"], repair)
        ext = self._workspace.module
        dtype = np.float32 if manifest["precision"] == "float" else np.float64
        if ext.real_size != np.dtype(dtype).itemsize or ext.n_z != qp.n or ext.n_con != qp.m \
                or ext.n_theta != qp.theta_layout.size:
            raise ManifestMismatchError(f"{path}: the built extension does not match "
                                        f"{self.folder / 'manifest.json'}; rerun generate --force")
        self._theta = np.zeros(qp.theta_layout.size, dtype)
        self._z = np.zeros(qp.n, dtype)
        self._y = np.zeros(qp.m, dtype)
        self._solved_once = False
        self._good: tuple[np.ndarray, np.ndarray] | None = None
        self._rho = float(self.settings.rho)

    def solve(self, theta) -> SolveResult:
        start = time.perf_counter()
        self._theta[:] = check_theta(theta, self.qp.theta_layout.size)
        workspace = self._workspace
        with workspace.lock:
            ext = workspace.module
            if workspace.owner is not self:
                # Another solver object used this workspace: restore our own state.
                if workspace.owner is not None and ext.rho() != self._rho:
                    ext.set_rho(self._rho)
                if self._solved_once:
                    ext.warm_start(self._z, self._y)
                else:
                    ext.cold_start()
                workspace.owner = self
            flag, status, iterations, objective, *_ = ext.solve(self._theta, self._z, self._y)
            self._rho = ext.rho()
            result = make_result(self._z, osqp_status(status) if flag == 0 else SolveStatus.FAILED,
                                 iterations, time.perf_counter() - start, objective)
            if flag == INVALID_DATA_FLAG:
                result.detail = f"{self.qp.name}: invalid QP data (see backends/validation.py)"
            if result.ok:
                self._good = (self._z.copy(), self._y.copy())
            elif self._good is not None:
                # A failed iterate is no warm start: the next solve begins at the last good one.
                self._z[:], self._y[:] = self._good
                ext.warm_start(self._z, self._y)
        self._solved_once = True
        return result

    def cold_start(self) -> None:
        """Start the next solve from x = 0, y = 0, as the first one (ρ stays as adapted)."""
        with self._workspace.lock:
            self._solved_once = False
            if self._workspace.owner is self:
                self._workspace.owner = None  # the next solve restores ρ and cold-starts

    def shift_warm_start(self, steps: int) -> None:
        """Warm-start the next solve from the last iterate moved ``steps`` stages ahead
        (what InterpretedSolver.shift_warm_start does; see backends/warm_start.py)."""
        if not self._solved_once or steps <= 0 or not shifting(self.settings):
            return
        x, y = shift_iterate(self.qp, self._z, self._y, steps)
        if np.isfinite(x).all() and np.isfinite(y).all():
            self._load_iterate(x, y)

    def warm_start(self, x: np.ndarray, y: np.ndarray) -> None:
        """Start the next solve (and later shifts) from the primal-dual pair (x, y)."""
        if self.settings.warm_start:
            self._load_iterate(x, y)
            self._good = (self._z.copy(), self._y.copy())
            self._solved_once = True

    def _load_iterate(self, x: np.ndarray, y: np.ndarray) -> None:
        self._z[:] = x
        self._y[:] = y
        with self._workspace.lock:
            self._workspace.module.warm_start(self._z, self._y)
            if self._workspace.owner is not self and self._workspace.owner is not None \
                    and self._workspace.module.rho() != self._rho:
                self._workspace.module.set_rho(self._rho)
            self._workspace.owner = self
