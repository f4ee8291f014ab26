"""Shipped files name no folder of the machine they were written on: a command in the README,
a default in the code or a config that points at a scratch or workspace folder (the SCRATCH
prefixes below) does not exist on a reader's machine."""

from pathlib import Path

ROOT = Path(__file__).parents[1]
SCRATCH = ("/" + "tmp/", "/" + "work/")  # spelt apart: this file is shipped too


def _shipped():
    yield ROOT / "README.md"
    for folder, pattern in (("dmpc_codegen", "*.py"), ("scripts", "*.py"), ("configs", "*.yaml"),
                            ("tests", "*.py")):
        yield from sorted((ROOT / folder).rglob(pattern))


def test_no_shipped_file_names_a_scratch_or_workspace_folder():
    found = [f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
             for path in _shipped()
             for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1)
             if any(s in line for s in SCRATCH)]
    assert found == []
