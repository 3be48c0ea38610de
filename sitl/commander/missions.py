"""The commander's mission requests (MISSION_COUNT/ITEM, CLEAR_ALL, SET_CURRENT,
MAV_CMD_MISSION_START): what a request does to the stored mission (`MissionStore`,
sitl/mission/store.py) and to its execution (`MissionProgress`, `MissionTask`,
sitl/mission/executor.py). A part of `sitl.commander.Commander` (a mixin: the same
public methods, kept apart to keep the commander short).
"""
from __future__ import annotations

from sitl.api import MissionItem, Mode, Result
from sitl.mission.store import Rejection, check_item
from sitl.mission.executor import MissionTask


class MissionRequests:
    """Needs of the host: mission (MissionStore), progress (MissionProgress), mode, armed,
    state, task, task_context(), _enter(mode, task), _apply(events), _refuse(reason)."""

    # read-only views (their owners are the store and the progress)
    mission_items = property(lambda self: self.mission.items)
    mission_current = property(lambda self: self.progress.current)
    mission_state = property(lambda self: self.progress.state)

    def mission_check(self, item: MissionItem) -> Rejection | None:
        """None if ``item`` can be flown, else why (a str naming the field at fault)."""
        return check_item(item)

    def mission_set(self, items: list[MissionItem]) -> Result:
        why = self.mission.replace(items)
        if why:
            return self._refuse(f"Mission rejected: {why}")
        self.progress.loaded(len(items))
        if self.mode == Mode.MISSION:
            self._enter(Mode.HOLD if not items else Mode.MISSION, None)
        return Result.accept()

    def mission_clear(self) -> Result:
        return self.mission_set([])

    def mission_start(self, seq: int | None = None) -> Result:
        if seq is not None:
            r = self.mission_set_current(seq)
            if not r.ok:
                return r
        if self.mode == Mode.MISSION:
            return Result.accept()
        return self.set_mode(Mode.MISSION)

    def mission_set_current(self, seq: int) -> Result:
        if not self.mission.has(seq):
            return self._refuse(f"Mission item {seq} does not exist "
                                f"({len(self.mission.items)} items)")
        restart = self.mode == Mode.MISSION and self.state is not None and self.armed
        self.progress.jump(seq, restart)
        if restart:
            prev = self.task.traj
            self.task = MissionTask()
            self._apply(self.task.activate(self.task_context(), prev))
        return Result.accept()
