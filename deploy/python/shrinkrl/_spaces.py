"""Box spaces: gymnasium.spaces.Box when Gymnasium is importable, else a small
class with the same fields and methods the module's users need."""

import numpy as np

try:  # Gymnasium is optional: not a Debian package.
    from gymnasium.spaces import Box  # type: ignore
except ImportError:  # pragma: no cover - depends on the machine

    class Box:
        """A box in R^n: `shape`, `dtype`, `low`, `high`, `sample()`,
        `contains(x)`, `seed(s)`, as gymnasium.spaces.Box has them."""

        def __init__(self, low, high, shape=None, dtype=np.float64, seed=None):
            self.dtype = np.dtype(dtype)
            if shape is None:
                shape = np.shape(low)
            self.shape = tuple(int(d) for d in shape)
            self.low = np.broadcast_to(np.asarray(low, self.dtype), self.shape).copy()
            self.high = np.broadcast_to(np.asarray(high, self.dtype), self.shape).copy()
            self._rng = np.random.default_rng(seed)

        def seed(self, seed=None):
            self._rng = np.random.default_rng(seed)
            return [seed]

        def sample(self):
            """Uniform in the box where both bounds are finite, normal where
            neither is, as Gymnasium samples."""
            bounded = np.isfinite(self.low) & np.isfinite(self.high)
            out = self._rng.standard_normal(self.shape)
            u = self._rng.uniform(size=self.shape)
            out[bounded] = self.low[bounded] + u[bounded] * (
                self.high[bounded] - self.low[bounded])
            return out.astype(self.dtype)

        def contains(self, x):
            x = np.asarray(x)
            return bool(x.shape == self.shape and np.can_cast(x.dtype, self.dtype)
                        and np.all(x >= self.low) and np.all(x <= self.high))

        def __contains__(self, x):
            return self.contains(x)

        def __repr__(self):
            return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


def batch(space, n):
    """The space of n stacked samples of `space`."""
    return Box(np.broadcast_to(space.low, (n,) + space.shape),
               np.broadcast_to(space.high, (n,) + space.shape),
               dtype=space.dtype)
