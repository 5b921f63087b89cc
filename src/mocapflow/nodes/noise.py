"""The noise source of the paper's section 2.4: Euler-angle Gaussian noise on a motion."""

from __future__ import annotations

from typing import Annotated

import numpy as np

from mocapflow.analysis import add_euler_noise
from mocapflow.data.motion import Motion
from mocapflow.data.params import Params, merged
from mocapflow.flow import Doc, Range, node
from mocapflow.nodes._common import with_rotations


@node("mocapflow.noise.euler", category="noise", title="Euler-angle noise")
def euler_noise(motion: Annotated[Motion, Doc("the motion to perturb")],
                params: Annotated[Params | None, Doc("a sweep's entry; its sigma_deg and seed override the settings")]
                = None,
                sigma_deg: Annotated[float, Range(0, 90), Doc("standard deviation, degrees")] = 2.0,
                seed: Annotated[int, Range(0, None), Doc("of the random generator: the same seed, the same noise")]
                = 0) -> Motion:
    """Add white Gaussian noise of σ degrees to each Euler angle of every joint, independently,
    in each joint's own rotation order (section 2.5 of the paper). Seeded: the same seed gives
    the same noise. A sweep's ``sigma_deg`` and ``seed`` replace the settings."""
    s = merged(params, sigma_deg=sigma_deg, seed=seed)
    rng = np.random.default_rng(int(s["seed"]))
    rotations = np.stack([add_euler_noise(motion.rotations[j], float(s["sigma_deg"]), order, rng)
                          for j, order in enumerate(motion.skeleton.orders)])
    return with_rotations(motion, rotations, f" + noise {s['sigma_deg']}°")
