"""ask_nicely: ask the humans for help on ``cmd/say`` (kind help) and wait for a change.

Phases: ask (the arm goes to the safe pose, the request is said) -> wait. Success when
the situation changes after the request (a human or the helper comes into view, bricks appear, the
light rises, the button appears: the ``watch`` scalars), failure at the timeout.
Params: ``text``, ``watch`` (scalar names), ``light_rise`` (default 0.1).
"""

from __future__ import annotations

from services.policies.skills.base import Skill
from services.policies.types import Action, Observation, StepResult

WATCH = ("human_present", "helper_present", "bricks_on_table", "button_present", "light")


class AskNicely(Skill):
    name = "ask_nicely"
    needs_sight = False  # speech

    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        self.before: dict[str, float] = {}
        self.text = str(self.params.get("text", "Could somebody help me, please?"))
        self.watch = tuple(self.params.get("watch", WATCH))

    def _changed(self, obs: Observation) -> str:
        for name in self.watch:
            now, was = obs.scalar(name), self.before.get(name, 0.0)
            if name == "light":
                if now - was >= float(self.params.get("light_rise", 0.1)):
                    return f"light rose {was:.2f} -> {now:.2f}"
            elif now > was + 0.5:
                return f"{name} {was:g} -> {now:g}"
        return ""

    def _step(self, obs: Observation) -> StepResult:
        if self.phase == "start":
            self.before = {n: obs.scalar(n) for n in self.watch}
            self.set_phase("wait")
            return self.running(Action(arm=self.kin.ready.copy(), speed=self.cfg.speed,
                                       say=(self.text, "help"), tool_target=None), "asked for help")
        change = self._changed(obs)
        if change:
            return self.success(Action(arm=self.kin.ready.copy()), change)
        return self.running(Action(arm=self.kin.ready.copy()), "waiting for help")
