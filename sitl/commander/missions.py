"""The commander's mission requests (MISSION_COUNT/ITEM, CLEAR_ALL, SET_CURRENT,
MAV_CMD_MISSION_START): what a request does to the stored mission (`MissionStore`,
sitl/mission/store.py) and to its execution (`MissionProgress`, `MissionTask`,
sitl/mission/executor.py). A part of `sitl.commander.Commander` (a mixin: the same
public methods, kept apart to keep the commander short).
"""
from __future__ import annotations

from sitl.api import MissionItem, Mode, Result
from sitl.mission import items as I
from sitl.mission.store import Rejection, check_item, item_ned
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
        why = self.mission.replace(items, self.home.alt_amsl, self.params["NAV_ACC_RAD"])
        if why:
            r = self._refuse(f"Mission rejected: {why}")
            # the field at fault travels with the reason (-> MAV_MISSION_RESULT)
            return Result(False, Rejection(r.reason, getattr(why, "field", "")))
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

    def mission_action(self, it: MissionItem) -> None:
        """Carry out a mission item without a position flight (the mission task reported
        it): DO_SET_HOME here, camera / gimbal / output items on the payload."""
        if it.command == I.DO_SET_HOME:
            if it.param1 == 1.0 or (it.x == 0 and it.y == 0) or self.state is None:
                if self.state is not None:
                    self.set_home(self.state.pos_ned)
            else:
                self.set_home(self.home.lla_to_ned(it.x * 1e-7, it.y * 1e-7, it.z))
            return
        here = self.state.pos_ned if self.state is not None else (0.0, 0.0, 0.0)
        self.payload.mission_item(it, lambda i: item_ned(i, self.home, here))

    def mission_land_start(self) -> Result:
        """MAV_CMD_DO_LAND_START: fly the mission from its DO_LAND_START item (the landing
        sequence), in AUTO.MISSION; refused without one."""
        for it in self.mission.items:
            if it.command == I.DO_LAND_START:
                if not self.armed or self.landed:
                    return self._refuse("Land start denied: vehicle not in the air",
                                        temporary=True)
                return self.mission_start(it.seq)
        return self._refuse("Land start denied: the mission has no DO_LAND_START item")
