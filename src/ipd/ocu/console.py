"""The operator console (``ipd ocu``): the thesis's curses OCU (ch. 3.1) on Textual.

What it shows comes over JAUS, as any OCU would see it: Query Component Status (state and what
runs), Query Behavior 1/2 (parameters, steps counted in parameter 4, protocol stage in parameter 6),
Query Global Pose (heading) and Query Auxiliary Actuators (the commanded flipper angles). The
service's status page (``/status``) adds what JAUS does not carry: the measured flipper angles and
the behaviour tree with each node's status. Without the page the console still works on JAUS alone.

Keys send the commands of ``ipd send`` through the same client (:class:`ipd.ocu.client.OcuClient`):
descend and shutdown ask for a confirmation first; emergency is one key (``e``) and needs no
control. Every network call runs in a worker thread, so the screen never waits on the robot.
"""

from __future__ import annotations

import contextlib
import json
import math
import threading
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

from textual import work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.css.query import NoMatches
from textual.markup import escape
from textual.screen import ModalScreen
from textual.widgets import Button, Footer, Header, Input, Label, RichLog, Static

import jaus_codec as jc
from ipd.core.stair_geometry import StairParams
from ipd.ocu.client import GPOS, IPD, PD, NoReply
from ipd.service.behaviours import (
    BEHAVIOURS,
    BY_KIND,
    BY_RUNNING_CODE,
    FRONT_AUX,
    IDLE_CODE,
    REAR_AUX,
    read_secondary_status,
    set_aux_message,
    set_behavior_message,
    wrench_message,
)
from ipd.service.lifecycle import READY, STATE_NAMES

# Report Component Status's secondary code -> what the operator reads (ipd.service.behaviours).
RUNNING_NAMES = {IDLE_CODE: "idle", **{b.running_code: b.label for b in BEHAVIOURS}}
STATUS_GLYPH = {
    "SUCCESS": "[green]✔[/]",
    "FAILURE": "[red]✘[/]",
    "RUNNING": "[yellow]●[/]",
    "INVALID": "[dim]·[/]",
}
POLL_S = 0.5
WRENCH_STEP_PCT = 25.0


DEFAULT_STAIRS = StairParams(7.0, 11.0, 12, 0.0)  # as ``ipd run``'s default staircase


def stairs_text(s: StairParams) -> str:
    """Set Behavior parameters 1, 2, 3 and 5 (thesis table 3-6) as the operator reads them."""
    return f"rise {s.rise_in:g} in, run {s.run_in:g} in, {s.steps} steps, heading {s.heading_deg:g} deg"


@dataclass
class Telemetry:
    """One poll of the robot."""

    state: str | None = None
    running: str | None = None
    last_outcome: str | None = None  # how the last behaviour ended (Report Component Status)
    step_count: int | None = None
    stage: int | None = None
    stage_name: str | None = None
    heading_deg: float | None = None
    flippers_deg: tuple[float | None, float | None] = (None, None)  # measured (status page)
    aux_commanded_deg: tuple[float | None, float | None] = (None, None)  # last commanded (JAUS)
    tree: list[dict[str, Any]] | None = None  # None: no status page
    error: str | None = None
    page_error: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


class OcuLink(Protocol):
    """The console's view of the robot; :class:`JausLink` is the real one, tests pass a fake."""

    def poll(self) -> Telemetry: ...

    def perform(self, command: str, **params: Any) -> dict[str, Any]: ...

    def close(self) -> None: ...


class JausLink:
    """:class:`OcuLink` over JAUS UDP (the ``ipd send`` client) plus the optional status page."""

    def __init__(self, client: Any, status_url: str | None = None, http_timeout: float = 1.0) -> None:
        self.jc = jc
        self.client = client
        self.status_url = status_url
        self.http_timeout = http_timeout
        self._lock = threading.Lock()  # one conversation at a time on the one socket

    def close(self) -> None:
        self.client.close()

    # -- reading --------------------------------------------------------------------------------------
    def poll(self) -> Telemetry:
        jc, ocu = self.jc, self.client
        out = Telemetry()
        try:
            with self._lock:
                status = ocu.query(jc.QueryComponentStatus(), IPD, jc.ReportComponentStatus)["fields"]
                code = status["primary_status_code"]
                secondary, out.last_outcome = read_secondary_status(status.get("secondary_status_code", 0))
                out.state = STATE_NAMES.get(code, f"status {code}")
                out.running = RUNNING_NAMES.get(secondary, f"code {secondary}") if code == READY else None
                behaviour = BY_RUNNING_CODE.get(secondary) if code == READY else None
                if behaviour is not None and behaviour.behavior is not None:
                    query = jc.QueryBehavior(behavior=behaviour.behavior)
                    report = ocu.query(query, IPD, jc.ReportBehavior)
                    fields_ = report["fields"]
                    if fields_.get("presence_vector"):
                        out.step_count = fields_.get("parameter_4")
                        stage = fields_.get("parameter_6")
                        out.stage = int(stage) if stage is not None else None
                        out.extra["parameters"] = {
                            k: fields_.get(k)
                            for k in ("parameter_1", "parameter_2", "parameter_3", "parameter_5")
                        }
                pose = ocu.query(jc.QueryGlobalPose(), GPOS, jc.ReportGlobalPose)["fields"]
                yaw = pose.get("yaw_rad")
                out.heading_deg = math.degrees(yaw) % 360.0 if yaw is not None else None
                aux = ocu.query(jc.QueryAuxiliaryActuators(), IPD, jc.ReportAuxiliaryActuators)["fields"]
                out.aux_commanded_deg = tuple(  # type: ignore[assignment]
                    math.degrees(aux[f"aux_actuator_{k}"])
                    if aux.get(f"aux_actuator_{k}") is not None
                    else None
                    for k in (FRONT_AUX, REAR_AUX)
                )
        except NoReply as exc:
            out.error = str(exc)
        except OSError as exc:
            out.error = f"network: {exc.strerror or exc}"
        except Exception as exc:  # an odd reply must not take the console down: shown, not raised
            out.error = f"{type(exc).__name__}: {exc}"
        if self.status_url:
            self._page(out)
        return out

    def _page(self, out: Telemetry) -> None:
        try:
            with urllib.request.urlopen(self.status_url, timeout=self.http_timeout) as reply:
                page = json.loads(reply.read().decode("utf-8"))
        except (urllib.error.URLError, OSError, ValueError) as exc:
            out.page_error = f"status page {self.status_url}: {getattr(exc, 'reason', exc)}"
            return
        flippers = page.get("flippers") or {}
        out.flippers_deg = (flippers.get("front_deg"), flippers.get("rear_deg"))
        out.tree = page.get("tree") or []
        out.stage_name = page.get("stage_name")
        running = BY_KIND.get(page.get("behaviour"))  # type: ignore[arg-type]
        if out.step_count is None and running is not None and running.behavior is not None:
            out.step_count = page.get("step_count")
        if out.heading_deg is None:
            out.heading_deg = page.get("heading_deg")

    # -- commanding -----------------------------------------------------------------------------------
    def perform(self, command: str, **params: Any) -> dict[str, Any]:
        """One ``ipd send`` command; the reply as ``ipd send`` prints it."""
        jc, ocu = self.jc, self.client
        simple = {
            "standby": jc.Standby,
            "resume": jc.Resume,
            "reset": jc.Reset,
            "clear-emergency": jc.ClearEmergency,
            "shutdown": jc.Shutdown,
        }
        try:
            with self._lock:
                if command in simple:
                    return ocu.command(simple[command](), IPD)
                if command == "emergency":
                    return ocu.command(jc.SetEmergency(emergency_code=1), IPD, take_control=False)
                if command == "set-behavior":
                    message = set_behavior_message(params["behavior"], params["stairs"])
                    return ocu.command(message, IPD)
                if command == "set-aux":
                    message = set_aux_message(params.get("front_deg"), params.get("rear_deg"))
                    return ocu.command(message, IPD)
                if command == "wrench":
                    return ocu.command(wrench_message(params.get("linear", 0.0), params.get("turn", 0.0)), PD)
        except NoReply as exc:
            return {"message": command, "error": str(exc)}
        except OSError as exc:
            return {"message": command, "error": f"network: {exc.strerror or exc}"}
        except (ValueError, KeyError, TypeError, self.jc.EncodeError) as exc:  # e.g. an angle out of range
            return {"message": command, "error": f"{type(exc).__name__}: {exc}"}
        raise ValueError(f"unknown command {command!r}")


# ------------------------------------------------------------------------------------------- screens
class ConfirmScreen(ModalScreen[bool]):
    """A yes/no question; ``y``/Enter on Yes confirms, ``n``/Escape cancels."""

    BINDINGS: ClassVar = [Binding("y", "answer(True)", "yes"), Binding("n,escape", "answer(False)", "no")]
    DEFAULT_CSS = """
    ConfirmScreen { align: center middle; }
    #dialog { width: 64; height: auto; border: thick $warning; padding: 1 2; background: $surface; }
    #dialog Horizontal { height: auto; margin-top: 1; }
    #dialog Button { margin-right: 2; }
    """

    def __init__(self, question: str) -> None:
        super().__init__()
        self.question = question

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label(self.question, id="question")
            with Horizontal():
                yield Button("Yes (y)", id="yes", variant="warning")
                yield Button("No (n)", id="no", variant="primary")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_answer(self, answer: bool) -> None:
        self.dismiss(answer)


class AuxScreen(ModalScreen[tuple[float | None, float | None] | None]):
    """Front (aux 5) and rear (aux 6) flipper targets in degrees; empty leaves one alone."""

    BINDINGS: ClassVar = [Binding("escape", "cancel", "cancel")]
    DEFAULT_CSS = """
    AuxScreen { align: center middle; }
    #aux { width: 60; height: auto; border: thick $accent; padding: 1 2; background: $surface; }
    """

    def compose(self) -> ComposeResult:
        with Vertical(id="aux"):
            yield Label("Set Auxiliary Actuators (degrees; empty = leave alone), Enter sends")
            yield Input(placeholder="front track (aux 5)", id="front")
            yield Input(placeholder="rear track (aux 6)", id="rear")
            yield Label("", id="aux-error")

    def on_input_submitted(self, event: Input.Submitted) -> None:
        values: list[float | None] = []
        for name in ("front", "rear"):
            text = self.query_one(f"#{name}", Input).value.strip()
            try:
                values.append(float(text) if text else None)
            except ValueError:
                self.query_one("#aux-error", Label).update(f"{name}: not a number: {text!r}")
                return
        if values == [None, None]:
            self.query_one("#aux-error", Label).update("give a front or a rear angle")
            return
        self.dismiss((values[0], values[1]))

    def action_cancel(self) -> None:
        self.dismiss(None)


# ----------------------------------------------------------------------------------------------- app
def tree_text(rows: list[dict[str, Any]] | None, page_error: str | None = None) -> str:
    """The behaviour tree as indented lines with a status glyph and the node's feedback."""
    if rows is None:
        return f"[dim]{page_error or 'no status page: the tree needs ipd run --http'}[/]"
    if not rows:
        return "[dim]no tree running[/]"
    depth: dict[int, int] = {}
    lines = []
    for row in rows:
        parent = row.get("parent")
        depth[row["id"]] = 0 if parent is None else depth.get(parent, 0) + 1
        glyph = STATUS_GLYPH.get(str(row.get("status")), "?")
        feedback = str(row.get("feedback") or "")
        name = escape(str(row.get("name", "")))
        line = f"{'  ' * depth[row['id']]}{glyph} {name}"
        if feedback:
            line += f"  [dim]{escape(feedback)}[/]"
        lines.append(line)
    return "\n".join(lines)


def _deg(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f} deg"


class OcuApp(App[int]):
    """Live state on top, the tree below, replies in a log; keys in the footer."""

    TITLE = "ipd ocu"
    CSS = """
    #live { height: auto; border: round $primary; padding: 0 1; }
    #live Static { width: 1fr; }
    #tree { height: 1fr; border: round $secondary; padding: 0 1; overflow-y: auto; }
    #log { height: 8; border: round $panel; }
    """
    BINDINGS: ClassVar = [
        Binding("a", "ascend", "ascend"),
        Binding("d", "descend", "descend"),
        Binding("e", "emergency", "EMERGENCY", priority=True),
        Binding("c", "command('clear-emergency')", "clear emerg."),
        Binding("x", "aux", "flippers"),
        Binding("s", "command('standby')", "standby"),
        Binding("r", "command('resume')", "resume"),
        Binding("R", "command('reset')", "reset"),
        Binding("S", "shutdown", "shutdown"),
        Binding("up", "wrench(1, 0)", "drive", show=False),
        Binding("down", "wrench(-1, 0)", "back", show=False),
        Binding("left", "wrench(0, -1)", "left", show=False),
        Binding("right", "wrench(0, 1)", "right", show=False),
        Binding("space", "wrench(0, 0)", "stop wrench", show=False),
        Binding("q", "quit", "quit"),
    ]

    def __init__(
        self, link: OcuLink, stairs: StairParams = DEFAULT_STAIRS, poll_s: float = POLL_S, target: str = ""
    ) -> None:
        super().__init__()
        self.link = link
        self.stairs = stairs
        self.poll_s = poll_s
        self.target = target
        self.telemetry = Telemetry()
        self.replies: list[dict[str, Any]] = []  # every command's reply, in order (tests read it)
        self.polls = 0

    def compose(self) -> ComposeResult:
        yield Header()
        with Vertical(id="live"):
            yield Static("state: -", id="state")
            yield Static("behaviour: -", id="behaviour")
            yield Static("steps counted: -", id="steps")
            yield Static("heading: -", id="heading")
            yield Static("flippers: -", id="flippers")
            yield Static(f"stairs for a/d: {stairs_text(self.stairs)}", id="stairs")
        yield Static("", id="tree")
        log = RichLog(id="log", markup=False, wrap=True)
        log.can_focus = False  # the arrow keys drive the robot, they do not scroll the log
        yield log
        yield Footer()

    def on_mount(self) -> None:
        self.sub_title = self.target
        self.poll()
        self.set_interval(self.poll_s, self.poll)

    def on_unmount(self) -> None:
        self.link.close()

    # -- live view ------------------------------------------------------------------------------------
    @work(thread=True, exclusive=True, group="poll")
    def poll(self) -> None:
        telemetry = self.link.poll()
        wrench = self.wrench
        if wrench and any(wrench.values()):
            # Keep the tele-operation wrench alive: the IPD lets it lapse after
            # profile.teleop_timeout_s (1 s) without a fresh Set Wrench Effort.
            self.link.perform("wrench", **wrench)
        self.call_from_thread(self.show, telemetry)

    def show(self, t: Telemetry) -> None:
        self.telemetry = t
        self.polls += 1
        with contextlib.suppress(NoMatches):  # a poll that returns while the app closes: no widgets
            self._show(t)

    def _show(self, t: Telemetry) -> None:
        state = t.state or "-"
        if t.error:
            state += f"  [red]({t.error})[/]"
        elif t.state == "Emergency":
            state = "[reverse red] EMERGENCY [/]"
        self.query_one("#state", Static).update(f"state: {state}")
        stage = f", stage {t.stage}" if t.stage is not None else ""
        stage += f": {t.stage_name}" if t.stage_name else ""
        ended = f" (last: {t.last_outcome})" if t.last_outcome and t.running == "idle" else ""
        self.query_one("#behaviour", Static).update(f"behaviour: {t.running or '-'}{stage}{ended}")
        self.query_one("#steps", Static).update(
            f"steps counted: {'-' if t.step_count is None else t.step_count}"
        )
        self.query_one("#heading", Static).update(f"heading: {_deg(t.heading_deg)}")
        front, rear = t.flippers_deg
        cf, cr = t.aux_commanded_deg
        self.query_one("#flippers", Static).update(
            f"flippers: front {_deg(front)}, rear {_deg(rear)}"
            f"   (commanded: front {_deg(cf)}, rear {_deg(cr)})"
        )
        self.query_one("#tree", Static).update(tree_text(t.tree, t.page_error))

    # -- commands -------------------------------------------------------------------------------------
    wrench: dict[str, float] | None = None  # the last tele-operation wrench, resent on every poll

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """While a dialog is open only its own keys and emergency act (no ascend behind a question)."""
        return not (isinstance(self.screen, ModalScreen) and action not in ("emergency", "quit"))

    @work(thread=True, group="command")
    def send(self, command: str, params: dict[str, Any] | None = None) -> None:
        reply = self.link.perform(command, **(params or {}))
        self.call_from_thread(self._replied, command, reply)

    def _replied(self, command: str, reply: dict[str, Any]) -> None:
        self.replies.append({"command": command, **reply})
        self.query_one("#log", RichLog).write(f"{command}: {json.dumps(reply)}")
        self.poll()

    def action_command(self, command: str) -> None:
        self.send(command)

    def action_emergency(self) -> None:
        self.send("emergency")

    def action_ascend(self) -> None:
        self.send("set-behavior", {"behavior": 1, "stairs": self.stairs})

    def action_descend(self) -> None:
        def answered(yes: bool | None) -> None:
            if yes:
                self.send("set-behavior", {"behavior": 2, "stairs": self.stairs})
            else:
                self.query_one("#log", RichLog).write("descend: cancelled")

        self.push_screen(ConfirmScreen(f"Descend the stairs?\n{stairs_text(self.stairs)}"), answered)

    def action_shutdown(self) -> None:
        def answered(yes: bool | None) -> None:
            if yes:
                self.send("shutdown")

        self.push_screen(ConfirmScreen("Shut the IPD down? (the service exits)"), answered)

    def action_aux(self) -> None:
        def answered(values: tuple[float | None, float | None] | None) -> None:
            if values is not None:
                self.send("set-aux", {"front_deg": values[0], "rear_deg": values[1]})

        self.push_screen(AuxScreen(), answered)

    def action_wrench(self, linear: int, turn: int) -> None:
        self.wrench = {"linear": linear * WRENCH_STEP_PCT, "turn": turn * WRENCH_STEP_PCT}
        self.send("wrench", self.wrench)
