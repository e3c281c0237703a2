"""The simulator's blocks of normal draws: the same numbers whichever way they are taken."""

from __future__ import annotations

import numpy as np

from sim.noise import NormalStream


def test_floats_and_arrays_hand_out_one_stream_across_blocks() -> None:
    sizes = [9, 4, 2, 1, 7] * 40  # 920 draws: past the 64-sample blocks many times
    mixed = NormalStream(np.random.default_rng(3), block=64)
    arrays = NormalStream(np.random.default_rng(3), block=64)
    taken: list[float] = []
    expected: list[float] = []
    for k, n in enumerate(sizes):
        # Alternate the two ways on one stream; the other stream takes arrays only.
        taken += mixed.floats(n) if k % 2 else mixed.take(n).tolist()
        expected += arrays.take(n).tolist()
    assert taken == expected
    assert all(type(x) is float for x in taken)
    # The first draws are the generator's first block, in order.
    assert taken[:9] == np.random.default_rng(3).standard_normal(64)[:9].tolist()
