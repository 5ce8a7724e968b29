"""Which pip extra of the stlc package provides a missing module, for error messages."""

from __future__ import annotations

# Top-level module -> the extra that installs it (python/pyproject.toml).
EXTRA_OF = {
    **dict.fromkeys(
        ("gymnasium", "mujoco", "panda_gym", "pybullet", "numba", "scipy", "cv2", "h5py"), "envs"
    ),
    **dict.fromkeys(
        ("torch", "stable_baselines3", "sb3_contrib", "gpytorch", "linear_operator", "tensorboard"), "learn"
    ),
    **dict.fromkeys(("tqdm", "rich", "sklearn", "matplotlib"), "learn"),
    **dict.fromkeys(("sbx", "jax", "jaxlib", "flax", "optax"), "sbx"),
    "ray": "sweep",
}


def install_hint(module: str | None) -> str:
    """How to install the package that provides `module` (a `ModuleNotFoundError.name`)."""
    top = (module or "").split(".")[0]
    if top == "robosuite":
        # Its metadata pins numpy<2 (through mink, which it never imports): no extra can hold it.
        return "install it with `pip install 'stlc[envs]'` then `pip install --no-deps robosuite==1.5.2`"
    extra = EXTRA_OF.get(top)
    if extra is None:
        return "install the pinned environment with `pip install -r python/requirements.txt`"
    return (
        f"install it with `pip install 'stlc[{extra}]'` (from a checkout: `pip install './python[{extra}]'`)"
    )
