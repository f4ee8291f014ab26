"""Stage 4: CasADi-generated C for the θ → (q, l, u [, P values]) map.

The problem's MX data function is wrapped into a function named ``<prefix>qpdata`` whose
outputs are densified (so the C code writes every entry of q, l, u, Px), and generated with a
header.  CasADi derives the names of its internal helpers from the file name, so every symbol
is prefixed.  The work-array sizes are returned so the wrapper can allocate them statically.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca


@dataclass(frozen=True)
class CasadiSources:
    function_name: str
    outputs: tuple[str, ...]
    sz_arg: int
    sz_res: int
    sz_iw: int
    sz_w: int


def generate_data_map(folder: Path, data_function: ca.Function, prefix: str, with_px: bool,
                      use_float: bool) -> CasadiSources:
    name = f"{prefix}qpdata"
    outputs = ("q", "l", "u") + (("Px",) if with_px else ())
    if data_function.n_in() != 1:
        raise ValueError(f"data function must have one input (theta), it has {data_function.n_in()}")
    if data_function.n_out() < len(outputs):
        raise ValueError(f"data function must have outputs {outputs}, it has {data_function.n_out()}")
    theta = ca.MX.sym("theta", data_function.sparsity_in(0).numel(), 1)
    results = data_function(ca.reshape(theta, data_function.size_in(0)))
    if not isinstance(results, (list, tuple)):
        results = [results]
    dense = [ca.densify(ca.vec(results[i])) for i in range(len(outputs))]
    fn = ca.Function(name, [theta], dense, ["theta"], list(outputs))
    options = {"with_header": True, "casadi_real": "float" if use_float else "double"}
    gen = ca.CodeGenerator(f"{name}.c", options)
    gen.add(fn)
    gen.generate(str(Path(folder)) + "/")
    return CasadiSources(name, outputs, int(fn.sz_arg()), int(fn.sz_res()), int(fn.sz_iw()),
                         int(fn.sz_w()))
