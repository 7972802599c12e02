"""A kickoff curriculum for soccer twos: the ball starts near the opponent goal, then moves back.

Sparse goal rewards are rarely reached by random play from the centre of a 32 m pitch. Starting
the learner's kickoffs with the ball ``advance`` metres towards the opponent goal (the env's
``reset(options={"ball_advance": a})``) makes the first goals likely; the advance then falls in
``stages`` equal steps to 0 (the real kickoff) over ``steps`` env steps, so the last part of
training, and every evaluation, play from the centre. The schedule is a pure function of the env
step, so a resumed run picks up the stage it stopped at. It follows the "start near the goal"
curricula of reverse-curriculum generation (Florensa et al. 2017), with a fixed schedule.
With ``striker=True`` the learner's striker moves forward with the ball (the env's
``striker_advance``): moving the ball alone leaves the striker 15 m behind it, with the
opponents' players nearer, so the first skill to learn is still the long run; moving both starts
the attack where it finishes, and the schedule then moves the whole attack back.

The stage in force reaches every env copy as ``env.default_reset_options`` (``VecEnv.set_attr``,
only when the stage changes): automatic resets place the ball by it. Evaluation envs are built
apart and keep the real kickoff.
"""

from __future__ import annotations

import math


class KickoffCurriculum:
    """The ball's kickoff advance (metres towards the opponent goal) as a function of env steps."""

    def __init__(self, advance: float, steps: int, stages: int = 8, striker: bool = False):
        if not (math.isfinite(advance) and 0.0 <= advance <= 13.0):
            raise ValueError(f"curriculum advance must be in [0, 13] metres, got {advance!r}")
        if steps < 1 or stages < 1:
            raise ValueError(f"curriculum steps and stages must be >= 1, got {steps} and {stages}")
        self.advance, self.steps, self.stages = float(advance), int(steps), int(stages)
        self.striker = bool(striker)
        self.driver = None  # the run it follows, once attached
        self.current: float | None = None  # the advance the copies were last sent

    def stage(self, env_step: int) -> int:
        """The stage in force at ``env_step``: 0 first, ``stages`` (the real kickoff) at the end."""
        return min(self.stages, env_step * self.stages // self.steps)

    def advance_at(self, env_step: int) -> float:
        """The kickoff ball's advance at ``env_step``: ``advance · (1 − stage / stages)``."""
        return self.advance * (1.0 - self.stage(env_step) / self.stages)

    def options(self, env_step: int) -> dict | None:
        """The reset options of ``env_step`` (None once the ball is back at the centre)."""
        advance = self.advance_at(env_step)
        if not advance:
            return None
        return {"ball_advance": advance, "striker_advance": advance} if self.striker else {"ball_advance": advance}

    def attach(self, driver) -> None:
        """Follow ``driver``'s env step on its VecEnv's copies, from now on, and log the stage."""
        self.driver = driver
        self.update()
        driver.step_hooks.append(self.update)

    def update(self) -> None:
        """Send the stage's options to the copies if it changed."""
        driver = self.driver
        advance = self.advance_at(driver.env_step)
        if advance != self.current:
            driver.venv.set_attr("default_reset_options", self.options(driver.env_step))
            driver.writer.add_scalar("curriculum/ball_advance", advance, driver.env_step)
            self.current = advance


def from_config(config, env_id: str) -> KickoffCurriculum | None:
    """The curriculum of a :class:`~baselines.common.selfplay.SelfPlayConfig` (None when off);
    a ``ValueError`` for an env without kickoffs."""
    if not config.curriculum_advance:
        return None
    if "soccer" not in env_id:
        raise ValueError(f"the kickoff curriculum places soccer twos' ball; {env_id} has none "
                         "(leave --curriculum-advance out)")
    return KickoffCurriculum(config.curriculum_advance, config.curriculum_steps, config.curriculum_stages,
                             striker=config.curriculum_striker)
