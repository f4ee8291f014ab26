"""Stage 5: the handwritten C API, the C test program and the Python extension, from templates.

Templates are package data (``templates/*.j2``); rendering is pure (no dates, no paths), so the
output depends only on the problem, the generated OSQP/CasADi sources and the precision.
"""

from __future__ import annotations

import hashlib
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path

import jinja2
import numpy as np
import osqp

TEMPLATE_PACKAGE = "dmpc_codegen.codegen"


@lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader(TEMPLATE_PACKAGE, "templates"),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,
    )


def render(template: str, **context) -> str:
    return environment().get_template(template).render(**context)


def templates_hash() -> str:
    """SHA-256 over every template: a template change invalidates generated folders."""
    digest = hashlib.sha256()
    root = resources.files(TEMPLATE_PACKAGE).joinpath("templates")
    for entry in sorted(root.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".j2"):
            digest.update(entry.name.encode() + b"\0" + entry.read_bytes() + b"\0")
    return digest.hexdigest()


def c_literal(value: float) -> str:
    """Shortest round-trip decimal of a finite double, valid as a C literal."""
    text = repr(float(value))
    if text in ("inf", "-inf", "nan"):
        raise ValueError(f"cannot write {text} as a C constant")
    return text if any(c in text for c in ".eE") else text + ".0"


def c_identifier(name: str) -> str:
    return re.sub(r"\W", "_", name).upper()


def osqp_statuses() -> list[dict]:
    """OSQP's status values from the osqp package (``osqp.SolverStatus``, OSQP's own enum):
    the one source of solver.h's ``<PREFIX>SOLVED``..., checked against the C enum at build
    time by solver.c's static assertions."""
    return [{"name": name.removeprefix("OSQP_"), "osqp": name, "value": int(member.value)}
            for name, member in osqp.SolverStatus.__members__.items()]


def solver_context(qp, prefix: str, module: str, casadi_sources, osqp_version: str,
                   casadi_version: str, use_float: bool, parameters: str) -> dict:
    """Everything the templates need to know about one solver."""
    fields = [{"cname": c_identifier(f.name), "name": f.name, "offset": f.offset, "size": f.size}
              for f in qp.theta_layout.fields]
    return {
        "prefix": prefix,               # every C symbol starts with it: vertical_n100_solve
        "PREFIX": prefix.upper(),       # every macro: VERTICAL_N100_N_THETA
        "statuses": osqp_statuses(),
        "module": module,
        "problem": qp.name,
        "horizon": int(qp.horizon),
        "n": int(qp.n),
        "m": int(qp.m),
        "n_theta": int(qp.theta_layout.size),
        "nnz_P": int(qp.P.nnz),
        "with_px": bool(qp.p_depends_on_theta),
        "theta_fields": fields,
        "nominal_theta": [c_literal(v) for v in np.asarray(qp.nominal_theta(), float)],
        "real": "float" if use_float else "double",
        "parameters": parameters,
        "sz_arg": casadi_sources.sz_arg,
        "sz_res": casadi_sources.sz_res,
        "sz_iw": casadi_sources.sz_iw,
        "sz_w": casadi_sources.sz_w,
        "osqp_version": osqp_version,
        "casadi_version": casadi_version,
    }


def write_wrapper(folder: Path, context: dict) -> list[str]:
    """Write the C API (header + source), the C test program and the Python extension."""
    prefix = context["prefix"]
    files = {
        f"{prefix}solver.h": "solver.h.j2",
        f"{prefix}solver.c": "solver.c.j2",
        f"{prefix}test.c": "test.c.j2",
        f"{prefix}pyext.c": "pyext.c.j2",
    }
    for name, template in files.items():
        (Path(folder) / name).write_text(render(template, **context))
    return sorted(files)
