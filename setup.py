"""Build hook: the wheel carries the shipped studies and their data as ``rsea_design/examples/``.

Everything else is in pyproject.toml. The list of folders is ``EXAMPLE_PATHS`` in
``rsea_design/resources.py`` (read from that file: no package import at build time).
``rsea-design examples DIR`` copies them to a folder the user owns.
"""

import ast
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


def _example_paths():
    tree = ast.parse((HERE / "rsea_design" / "resources.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "EXAMPLE_PATHS"
                                                for t in node.targets):
            return ast.literal_eval(node.value)
    raise RuntimeError("rsea_design/resources.py: no EXAMPLE_PATHS")


class BuildPyWithExamples(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return                  # an editable install reads the checkout itself
        dest = Path(self.build_lib) / "rsea_design" / "examples"
        if dest.exists():
            shutil.rmtree(dest)
        for rel in _example_paths():
            src = HERE / rel
            if src.is_dir():
                shutil.copytree(src, dest / rel, ignore=shutil.ignore_patterns("__pycache__"))
            elif src.is_file():
                (dest / rel).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest / rel)
            else:
                raise RuntimeError(f"{src}: an example path is missing")


setup(cmdclass={"build_py": BuildPyWithExamples})
