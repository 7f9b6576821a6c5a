from os import PathLike
from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str
__commit__: str

class Box:
    shape: tuple[int, ...]
    dtype: np.dtype
    low: npt.NDArray[np.float64]
    high: npt.NDArray[np.float64]
    def sample(self) -> npt.NDArray[np.float64]: ...
    def contains(self, x: Any) -> bool: ...
    def seed(self, seed: Optional[int] = ...) -> list[Optional[int]]: ...

def envs() -> list[dict[str, Any]]: ...
def make(task: Union[str, PathLike[str]], num_envs: int = ..., seed: int = ...,
         num_threads: int = ..., reset_noise: Optional[float] = ...) -> VectorEnv: ...

class VectorEnv:
    num_envs: int
    spec: dict[str, Any]
    metadata: dict[str, Any]
    single_observation_space: Box
    single_action_space: Box
    observation_space: Box
    action_space: Box
    @property
    def num_threads(self) -> int: ...
    @property
    def closed(self) -> bool: ...
    def reset(self, seed: Optional[int] = ..., options: Optional[dict[str, Any]] = ...
              ) -> tuple[npt.NDArray[np.float64], dict[str, Any]]: ...
    def step(self, actions: npt.ArrayLike) -> tuple[
        npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.bool_],
        npt.NDArray[np.bool_], dict[str, Any]]: ...
    def close(self) -> None: ...
    def __enter__(self) -> VectorEnv: ...
    def __exit__(self, *exc: Any) -> bool: ...

class Policy:
    file: str
    task: str
    spec: dict[str, Any]
    version: int
    hidden: list[int]
    warning: str
    obs_dim: int
    act_dim: int
    def act(self, obs: npt.ArrayLike, deterministic: bool = ...,
            rng: Optional[np.random.Generator] = ...) -> npt.NDArray[np.float64]: ...

def load_policy(run_dir: Union[str, PathLike[str]],
                checkpoint: Union[None, int, str, PathLike[str]] = ...) -> Policy: ...
def read_run(run_dir: Union[str, PathLike[str]], pandas: Optional[bool] = ...) -> dict[str, Any]: ...
