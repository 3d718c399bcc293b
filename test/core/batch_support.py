"""Shared check of the batch tests: one flight's rows of a batch against the same flight alone."""

from __future__ import annotations

import numpy as np

from tf_core.units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS


def assert_batch_flight_is_the_flight_alone(rows, log, label) -> None:
    """``rows``: (h, V, eta, alpha, iterations) per sample of one flight in a batch; ``log``: its
    FlightLog flown alone. Where every fixed-point solve took the same number of iterations the two
    agree to 1e-12 relative (test_stepper's bound for a batch); where a solve stopped one iteration
    apart (the tolerance crossed at another iterate), the end states agree to 1e-6 ft and ft/s."""
    a = np.array(rows)
    b = np.column_stack([log.h, log.V, log.eta, log.alpha, log.solve_iterations])
    assert a.shape == b.shape, label
    if np.array_equal(a[:, 4], b[:, 4]):
        rel = np.abs(a[:, :4] - b[:, :4]).max(0) / np.abs(b[:, :4]).max(0)
        assert rel.max() <= 1e-12, (label, rel)
    else:
        assert abs(a[-1, 0] - b[-1, 0]) * LENGTH_SCALE_FT <= 1e-6, label
        assert abs(a[-1, 1] - b[-1, 1]) * SPEED_OF_SOUND_FTPS <= 1e-6, label
