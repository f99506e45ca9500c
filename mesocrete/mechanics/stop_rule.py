"""When a run has answered its question (`loading.deliver`): the one stop rule.

The solver's driver feeds it every converged curve point; the studies use it to cut a
full curve where a shorter run would have stopped; the service's cost estimate asks it
how far a run will go.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..spec import Loading

#: What a run can deliver (loading.deliver), each answered on the way to the next.
QUESTIONS = ("modulus", "peak", "full")

#: Post-peak, 'peak' runs stop once the stress has fallen below this fraction of the peak.
PEAK_CONFIRM_FRACTION = 0.9
#: 'modulus' runs stop after this many increments (all elastic).
MODULUS_INCREMENTS = 6
#: A point is past the peak once its stress is this much below the peak (-).
POST_PEAK_MARGIN = 0.999
#: Strain at which 'peak' runs of the paper's specimens have confirmed their peak (-):
#: the strains at peak are 0.0015–0.0022 and the stress has fallen by 10 % well before.
EXPECTED_PEAK_RUN_STRAIN = 0.004


@dataclass
class StopRule:
    loading: Loading
    peak_stress: float = 0.0
    peak_index: int = -1
    n_points: int = 0
    post_peak: bool = False
    done: bool = False
    max_strain_before_peak: bool = False

    def add(self, strain: float, stress: float) -> bool:
        """Take the next curve point; True once the run should stop."""
        index = self.n_points
        self.n_points += 1
        if stress > self.peak_stress:
            self.peak_stress, self.peak_index = stress, index
        self.post_peak = (self.peak_index >= 0 and self.peak_index < index
                          and stress < self.peak_stress * POST_PEAK_MARGIN)
        deliver = self.loading.deliver
        if deliver == "modulus":
            done = self.n_points >= MODULUS_INCREMENTS
        elif deliver == "peak":
            done = self.post_peak and stress < PEAK_CONFIRM_FRACTION * self.peak_stress
        else:
            done = self.post_peak and stress < self.loading.stop_stress_fraction * self.peak_stress
        if strain >= self.loading.max_strain and not done:
            done = True
            self.max_strain_before_peak = deliver != "modulus" and not self.post_peak
        self.done = done
        return done

    @property
    def end_fraction(self) -> float:
        """The stress, relative to the peak, at which a post-peak run stops (-)."""
        if self.loading.deliver == "peak":
            return PEAK_CONFIRM_FRACTION
        return self.loading.stop_stress_fraction


@dataclass
class QuestionClock:
    """When each question up to the run's own would have been answered: the seconds at
    the curve point where a run delivering only that question stops. Measured in the run
    because the cost of an increment differs too much between the methods, and between
    Newton's and the relaxation's increments of one implicit run, to be read from step
    counts (the convergence study times each question with it)."""

    loading: Loading
    rules: dict[str, StopRule] = field(init=False)
    seconds: dict[str, float] = field(init=False, default_factory=dict)

    def __post_init__(self):
        own = QUESTIONS.index(self.loading.deliver)
        self.rules = {q: StopRule(self.loading.model_copy(update={"deliver": q}))
                      for q in QUESTIONS[:own]}

    def add(self, strain: float, stress: float, seconds: float) -> None:
        for question, rule in self.rules.items():
            if question not in self.seconds and rule.add(strain, stress):
                self.seconds[question] = seconds

    def finish(self, seconds: float) -> dict[str, float]:
        """{question: s} for every question up to the run's own (those a shorter run
        would not have stopped for yet end where this one did)."""
        return {q: self.seconds.get(q, seconds)
                for q in (*self.rules, self.loading.deliver)}


def expected_final_strain(loading: Loading) -> float:
    """About where a run of the paper's specimens stops (-): for cost estimates."""
    if loading.deliver == "modulus":
        return min(MODULUS_INCREMENTS * loading.strain_increment, loading.max_strain)
    if loading.deliver == "peak":
        return min(EXPECTED_PEAK_RUN_STRAIN, loading.max_strain)
    return loading.max_strain
