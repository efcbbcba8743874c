"""The rough walls' random numbers (docs/model.md, "Random numbers"): Philox4x32-10
against the known-answer vectors its authors publish, and the draw the engine makes
from it for (seed, step, grain, wall)."""

import numpy as np
import pytest

from utube import _core

# Random123 (Salmon et al., SC'11), tests/kat_vectors, the three "philox4x32 10" lines:
# counter (4 words), key (2 words) -> output (4 words).
KNOWN_ANSWERS = [
    ((0, 0, 0, 0), (0, 0), (0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8)),
    ((0xFFFFFFFF,) * 4, (0xFFFFFFFF,) * 2, (0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD)),
    (
        (0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344),
        (0xA4093822, 0x299F31D0),
        (0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1),
    ),
]


@pytest.mark.parametrize("counter, key, expected", KNOWN_ANSWERS)
def test_philox4x32_10_known_answers(counter, key, expected):
    """The engine's generator is Philox4x32-10, not only a generator consistent with
    itself: the multipliers, the Weyl key steps, the order of rounds and key steps and
    the number of rounds are all pinned by these three vectors."""
    assert _core.philox4x32_10(list(counter), list(key)) == expected


def test_the_wall_draw_is_philox_of_step_grain_wall_keyed_by_the_seed():
    """uniform(seed, step, grain, wall) = 53 bits of the first two output words of
    Philox4x32-10 with counter (step low, step high, grain, wall) and key (seed low,
    seed high), times 2^-53: in [0, 1), as docs/model.md describes the stream."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        seed = int(rng.integers(0, 2**63))
        step = int(rng.integers(0, 2**63))
        grain, wall = (int(v) for v in rng.integers(0, 2**32, 2))
        r0, r1, _, _ = _core.philox4x32_10(
            [step & 0xFFFFFFFF, step >> 32, grain, wall], [seed & 0xFFFFFFFF, seed >> 32]
        )
        bits = ((r0 << 21) ^ (r1 >> 11)) & (2**53 - 1)
        assert _core.philox_uniform(seed, step, grain, wall) == bits * 2.0**-53
