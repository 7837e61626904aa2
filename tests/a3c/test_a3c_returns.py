"""n-step returns and advantages against values computed by hand."""

from __future__ import annotations

import numpy as np
import pytest

from sumo_rl_drive.a3c.returns import advantages, bootstrap_value, n_step_returns


def test_terminal_rollout_bootstraps_from_zero() -> None:
    # gamma = 0.5, rewards 1, 2, 3, terminal: R2 = 3, R1 = 2 + 1.5 = 3.5, R0 = 1 + 1.75
    returns = n_step_returns([1.0, 2.0, 3.0], bootstrap_value(True, 8.0), 0.5)
    np.testing.assert_allclose(returns, [2.75, 3.5, 3.0])


def test_truncated_rollout_bootstraps_from_value_of_last_state() -> None:
    # V(s_T) = 8: R2 = 3 + 4 = 7, R1 = 2 + 3.5 = 5.5, R0 = 1 + 2.75 = 3.75
    returns = n_step_returns([1.0, 2.0, 3.0], bootstrap_value(False, 8.0), 0.5)
    np.testing.assert_allclose(returns, [3.75, 5.5, 7.0])


def test_paper_gamma_single_step_and_empty() -> None:
    np.testing.assert_allclose(n_step_returns([0.5], 10.0, 0.99), [0.5 + 9.9])
    assert n_step_returns([], 3.0, 0.99).shape == (0,)


def test_advantages_are_returns_minus_values() -> None:
    returns = n_step_returns([1.0, 0.0], 2.0, 0.9)  # [1 + 0.9 * 1.8, 1.8] = [2.62, 1.8]
    np.testing.assert_allclose(advantages(returns, [2.0, 2.5]), [0.62, -0.7])
    with pytest.raises(ValueError, match="shape"):
        advantages(returns, [1.0])
