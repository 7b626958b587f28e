"""Stop training once several evaluations in a row reach a return: the CartPole check's stop rule.

SB3's ``StopTrainingOnRewardThreshold`` stops on the first evaluation whose mean reaches the
threshold (it runs as ``callback_on_new_best``). One 10-episode evaluation of a policy that is
still unstable can reach 450 by chance: CartPole seed 1 stopped on 458 and 475 and its next 10
episodes averaged 436 and 423 (docs/dreamer.md). This rule runs as ``EvalCallback``'s
``callback_after_eval`` and asks for ``n_evals`` evaluations in a row at or above the threshold,
so a stop needs the policy to hold its level over ``n_evals * n_eval_episodes`` episodes spread
over ``(n_evals - 1) * eval_freq`` env steps of further training.
"""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback, EvalCallback


class StopOnConsecutiveEvals(BaseCallback):
    """Stop training once ``n_evals`` evaluations in a row have a mean return >= ``threshold``.

    Pass it as ``EvalCallback(..., callback_after_eval=StopOnConsecutiveEvals(450, 2))``; it reads
    the parent's ``last_mean_reward`` after every evaluation.

    Args:
        threshold: Mean evaluation return an evaluation must reach.
        n_evals: How many evaluations in a row must reach it (1 is SB3's threshold stop).
        verbose: 1 prints a line when it stops training.

    Raises:
        ValueError: If ``n_evals`` is below 1.
    """

    parent: EvalCallback

    def __init__(self, threshold: float, n_evals: int = 2, verbose: int = 0):
        super().__init__(verbose=verbose)
        if n_evals < 1:
            raise ValueError(f"n_evals={n_evals}: need at least 1 evaluation at or above the threshold")
        self.threshold = float(threshold)
        self.n_evals = int(n_evals)
        self.streak = 0

    def _on_step(self) -> bool:
        if not isinstance(self.parent, EvalCallback):
            raise TypeError("StopOnConsecutiveEvals runs as EvalCallback's callback_after_eval")
        self.streak = self.streak + 1 if self.parent.last_mean_reward >= self.threshold else 0
        stop = self.streak >= self.n_evals
        if stop and self.verbose >= 1:
            print(
                f"Stopping training: {self.streak} evaluations in a row with mean return >= "
                f"{self.threshold:g} (last {self.parent.last_mean_reward:.1f})"
            )
        return not stop
