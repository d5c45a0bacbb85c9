"""rsea-design: identification, uncertainty, synthesis and firmware export for rotary SEAs.

The pipeline, one subpackage a stage::

    io -> identify -> uncertainty -> synthesis / smc -> analysis -> report / export

Models and equations follow Kong, Bae & Tomizuka [JMD11], [TMECH12].
"""

__version__ = "0.1.0"

from .errors import RseaError  # noqa: E402
from .params import load_params  # noqa: E402

__all__ = ["__version__", "RseaError", "load_params"]
