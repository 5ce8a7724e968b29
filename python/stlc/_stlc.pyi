from typing import Any

import numpy as np

__version__: str

class CompileError(ValueError):
    diagnostics: list[dict[str, Any]]
    rendered: str

def _robustness_signal(
    formula: str, names: list[str], arrays: list[np.ndarray], is_bool: list[bool], dt: float
) -> np.ndarray: ...
def _check_array(name: str, obj: object) -> None: ...
