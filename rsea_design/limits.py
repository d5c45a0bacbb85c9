"""The limits on the work a file may ask for, in one place, each with its reason.

A study file, an SMC config or a results.json is data from someone else: it must
not be able to make the toolkit run out of memory or run for days by a number or a
few bytes. Every size knob of the schemas is bounded here and checked when the file
is validated (before anything runs), with a message naming the file and the key.
The bounds are one or two orders of magnitude above anything a design needs, so a
real study never meets them; a bigger job is split into several studies.

This module imports nothing of the toolkit (any package may use it).

>>> import yaml
>>> bounded_yaml("a: [1, 2]\\nb: {c: d}\\n", "s.yaml")
{'a': [1, 2], 'b': {'c': 'd'}}
>>> bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\\n" + "".join(
...     f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\\n"
...     for p, c in zip("abcdefgh", "bcdefghi"))
>>> bounded_yaml(bomb, "bomb.yaml")   # doctest: +ELLIPSIS
Traceback (most recent call last):
...
rsea_design.limits.LimitError: bomb.yaml: not a study file: its aliases expand to more than 100000 values...
"""

from __future__ import annotations

import os
from pathlib import Path

# ---- files ----------------------------------------------------------------------------------

#: a study / SMC config YAML: the shipped ones are < 4 kB; 1 MB is room for long comments
MAX_YAML_BYTES = 1 << 20
#: values of a YAML document once its aliases are expanded (each key, each list item): a study
#: has a few hundred; an alias bomb ("billion laughs", 1 kB) expands to 10^9
MAX_YAML_NODES = 100_000
#: nesting depth of a YAML document: a study nests 4 deep; deep nesting exhausts the stack
MAX_YAML_DEPTH = 64
#: a results.json: a Monte Carlo of 10^5 samples writes ~100 MB at most
MAX_RESULTS_BYTES = 512 << 20
#: a cache entry (one stage record)
MAX_CACHE_ENTRY_BYTES = 512 << 20

# ---- study sizes ----------------------------------------------------------------------------

#: points of a sweep grid (product of the value counts): each point is a full design (seconds
#: to minutes); 1000 points is a day on a small machine, and the grid is checked point by point
MAX_SWEEP_POINTS = 1000
#: Monte Carlo samples: each a sampled-loop walk on the nonlinear bench (~0.1 s)
MAX_MONTE_CARLO_SAMPLES = 100_000

# ---- SMC optimizer and bench ----------------------------------------------------------------

#: Phi values per axis of a layer grid (the grid is n_phi^2 x n_transition walks): the default
#: coarse grid is 8, the verification grid 16
MAX_GRID_PHI = 100
#: transition values of a layer grid (default 3)
MAX_GRID_TRANSITION = 20
#: candidate layers of one grid (n_phi^2 x n_transition), each one walk simulation: 20000 is
#: hours; 100000^2 would allocate 10^10 candidates and abort the process
MAX_GRID_CANDIDATES = 20_000
#: cost evaluations of the refinement (default 60)
MAX_EVALUATIONS = 10_000
#: points of the Pareto front kept (default 12)
MAX_PARETO_POINTS = 1000
#: simulation threads
MAX_THREADS = 256
#: plant substeps per controller sample (default 10): 1000 steps the plant at 1 us at 1 kHz;
#: 10^9 hangs the walk (10^9 steps per sample)
MAX_PLANT_SUBSTEPS = 1000
#: the controller sample time's lower bound [s] (100 kHz): a walk of a few seconds then takes
#: 10^5..10^6 controller steps
MIN_SAMPLE_TIME_S = 1e-5


class LimitError(ValueError):
    """A file asks for more than a limit of this module (the message names the file)."""


def check_file_size(path: str | Path, limit: int, what: str, error: type[Exception] = LimitError) -> None:
    """Raise ``error`` unless ``path`` is a regular file of at most ``limit`` bytes."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as err:
        raise error(f"{p}: {what} cannot be read ({err.strerror})") from None
    import stat

    if not stat.S_ISREG(st.st_mode):
        raise error(f"{p}: {what} is not a regular file (a folder, FIFO or device)")
    if st.st_size > limit:
        raise error(f"{p}: {what} is {st.st_size} bytes, more than the limit of {limit} "
                    f"(rsea_design.limits)")


def read_text_bounded(path: str | Path, limit: int, what: str,
                      error: type[Exception] = LimitError) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes (``error`` otherwise)."""
    check_file_size(path, limit, what, error)
    p = Path(path)
    with open(p, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise error(f"{p}: {what} is more than the limit of {limit} bytes (rsea_design.limits)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(f"{p}: {what} is not UTF-8 text (byte {err.start}: "
                    f"0x{data[err.start]:02x})") from None


def _expanded_size(root, max_nodes: int, max_depth: int, where: str) -> None:
    """Check the size of a composed YAML node graph as if its aliases were copies.

    Linear in the number of distinct nodes (sizes are memoized per node); a cycle
    (an anchor inside itself) is refused.
    """
    import yaml

    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        nid = id(node)
        if isinstance(node, yaml.MappingNode):
            kids = [n for kv in node.value for n in kv]
        elif isinstance(node, yaml.SequenceNode):
            kids = list(node.value)
        else:
            kids = []
        if done:
            on_path.discard(nid)
            size[nid] = 1 + sum(size[id(k)] for k in kids)
            depth[nid] = 1 + max((depth[id(k)] for k in kids), default=0)
            if size[nid] > max_nodes:
                raise LimitError(f"{where}: not a study file: its aliases expand to more than "
                                 f"{max_nodes} values (rsea_design.limits.MAX_YAML_NODES)")
            if depth[nid] > max_depth:
                raise LimitError(f"{where}: nested more than {max_depth} levels deep "
                                 f"(rsea_design.limits.MAX_YAML_DEPTH)")
            continue
        if nid in size:
            continue
        if nid in on_path:
            raise LimitError(f"{where}: an anchor is used inside itself (a recursive alias, "
                             f"line {node.start_mark.line + 1}); expected plain values")
        on_path.add(nid)
        stack.append((node, True))
        if len(on_path) > max_depth:
            raise LimitError(f"{where}: nested more than {max_depth} levels deep "
                             f"(rsea_design.limits.MAX_YAML_DEPTH)")
        for k in kids:
            if id(k) not in size:
                if id(k) in on_path:
                    raise LimitError(f"{where}: an anchor is used inside itself (a recursive "
                                     f"alias, line {k.start_mark.line + 1}); expected plain values")
                stack.append((k, False))


def bounded_yaml(text: str, where: str, max_nodes: int = MAX_YAML_NODES,
                 max_depth: int = MAX_YAML_DEPTH):
    """``yaml.safe_load(text)``, refusing documents that expand beyond the limits.

    The document is composed (a graph of nodes, aliases shared) and its expanded
    size and depth checked before any Python object is built. Raises ``LimitError``
    (too big, too deep, recursive) or ``yaml.YAMLError`` (not YAML); ``where`` names
    the file in messages.
    """
    import yaml

    loader = yaml.SafeLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except RecursionError:
            raise LimitError(f"{where}: nested too deeply (rsea_design.limits.MAX_YAML_DEPTH = "
                             f"{max_depth})") from None
        if node is None:
            return None
        _expanded_size(node, max_nodes, max_depth, where)
        return loader.construct_document(node)
    finally:
        loader.dispose()
