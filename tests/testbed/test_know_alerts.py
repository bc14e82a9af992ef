"""Alerts: risk assessment, legality verification against the YAML rule base, template and llm backends.

The llm backend is tested against a real HTTP server on 127.0.0.1 with scripted replies.
"""

from __future__ import annotations

import json
import pickle
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from know_support import at_step, body, episode

from envs.errors import InputError
from testbed.alerts import AlertBuilder, LLMBackend, Recommendation, RoadContext, RuleBase, assess
from testbed.alerts.compose import MAX_WORDS, word_count
from testbed.alerts.observer import AlertObserver

RULES = RuleBase.load()


def closing_on_lead(ttc_s: float, gap_m: float = 20.0, ego_speed_ms: float = 25.0, lane_id: int = 1, *extra):
    lead = body("lead-17", 5.0 + gap_m, speed_ms=ego_speed_ms - gap_m / ttc_s, lane_id=lane_id)
    return at_step(body("ego", 0.0, speed_ms=ego_speed_ms, lane_id=lane_id), lead, *extra, gap_m=gap_m, ttc_s=ttc_s,
                   lead_id="lead-17")


def ctx(**kw) -> RoadContext:
    base = dict(ego_speed_ms=25.0, speed_limit_ms=33.3, ego_lane_id=1, lanes_count=3, left_line="dashed",
                right_line="dashed", gap_m=60.0, ttc_s=10.0)
    return RoadContext(**(base | kw))


# ---------------------------------------------------------------------------------------- stage 1


@pytest.mark.parametrize("ttc_s, urgency", [(1.0, "critical"), (2.0, "high"), (4.0, "medium"), (8.0, "low")])
def test_urgency_from_ttc(ttc_s, urgency):
    risk = assess(closing_on_lead(ttc_s, gap_m=10.0 * ttc_s), 0.6)
    assert risk.urgency == urgency
    assert risk.primary.actor_id == "lead-17" and risk.primary.side == "ahead"
    assert risk.primary.distance_m == pytest.approx(10.0 * ttc_s)
    assert risk.primary.closing_speed_ms == pytest.approx(10.0)  # gap / ttc
    assert risk.accident_class == "rear_end"


def test_urgency_escalates_with_probability_crowding_and_trucks():
    assert assess(closing_on_lead(8.0, gap_m=80.0), 0.95).urgency == "high"
    crowd = [body(f"c{i}", 2.0 * i, 4.0, speed_ms=25.0, lane_id=2) for i in range(3)]
    assert assess(closing_on_lead(8.0, 80.0, 25.0, 1, *crowd), 0.6).urgency == "medium"
    truck = body("t", 15.0, speed_ms=20.0, lane_id=1, kind="truck", length_m=12.0)
    assert assess(at_step(body("ego", 0.0, speed_ms=25.0), truck, gap_m=3.5, ttc_s=9.0, lead_id="t"), 0.6).urgency \
        == "critical"  # TTC 3.5/5 = 0.7 s and a truck within 20 m: already critical, capped there
    assert assess(closing_on_lead(4.0, 40.0), 0.6, class_scores={"accident:side_swipe": 0.7,
                                                                  "accident:rear_end": 0.2}).accident_class \
        == "accident:side_swipe"


def test_side_agent_and_predicted_class():
    ego = body("ego", 0.0, speed_ms=25.0, lane_id=1)
    cutter = body("cut-3", 1.0, 2.6, heading_rad=-0.2, speed_ms=22.0, lane_id=2)  # alongside, drifting left
    risk = assess(at_step(ego, cutter), 0.7)
    assert risk.primary.side == "right" and risk.primary.lane_offset == 1
    assert risk.accident_class == "side_swipe"


# ---------------------------------------------------------------------------------------- stage 3


def test_legality_drops_lane_change_across_solid_line():
    recs = [Recommendation("brake"), Recommendation("change_lane_left")]
    out = RULES.verify(recs, ctx(ego_lane_id=0, left_line="solid"))
    assert out.recommendations == (Recommendation("brake"),) and not out.passed
    assert {(c.rule, c.verdict) for c in out.checks if c.action == "change_lane_left"} == {
        ("no_solid_line_crossing", "dropped"), ("target_lane_exists", "dropped")}
    assert RULES.verify(recs, ctx()).recommendations == tuple(recs)  # dashed line, lane 0 exists: legal


def test_legality_replaces_speeding_and_illegal_stop():
    out = RULES.verify([Recommendation("accelerate", target_speed_ms=40.0)], ctx())
    assert out.recommendations == (Recommendation("slow_down"),)
    assert {(c.rule, c.verdict, c.replacement) for c in out.checks} == {
        ("speed_limit", "replaced", "slow_down"), ("minimum_following_time", "ok", None)}  # 60 m at 25 m/s: 2.4 s
    assert RULES.verify([Recommendation("accelerate", 30.0)], ctx()).passed
    assert RULES.verify([Recommendation("stop_in_lane")], ctx(ttc_s=5.0)).recommendations == (
        Recommendation("slow_down"),)
    assert RULES.verify([Recommendation("stop_in_lane")], ctx(ttc_s=2.0)).passed  # stopping avoids a collision
    tail = RULES.verify([Recommendation("maintain_speed")], ctx(gap_m=25.0))  # 1 s headway
    assert tail.recommendations == (Recommendation("keep_distance"),)


def test_rule_base_errors_name_the_field(tmp_path):
    bad = tmp_path / "r.yaml"
    bad.write_text("rules:\n  - {id: x, actions: [brake], check: vibes, on_violation: drop}\n")
    with pytest.raises(InputError) as err:
        RuleBase.load(bad)
    assert str(err.value).startswith(f"{bad}: rules[0].check: unknown check 'vibes'")
    bad.write_text("rules:\n  - {id: x, actions: [fly], check: line_not_solid, on_violation: drop}\n")
    with pytest.raises(InputError, match=r"rules\[0\]\.actions"):
        RuleBase.load(bad)


def test_template_alert_is_legal_and_within_budget():
    builder = AlertBuilder(RULES)
    alert = builder.build(closing_on_lead(2.0, 40.0, lane_id=0), episode(params={"lanes_count": 3}), 0.8)
    assert alert["urgency"] == "high" and alert["backend"] == "template"
    assert "change_lane_left" in [r["action"] for r in alert["proposed"]]
    assert "change_lane_left" not in [r["action"] for r in alert["recommendations"]]  # lane 0: left edge is solid
    assert "left" not in alert["message"].lower() and not alert["legality"]["passed"]
    assert word_count(alert["message"]) <= MAX_WORDS["high"]
    again = builder.build(closing_on_lead(2.0, 40.0, lane_id=0), episode(params={"lanes_count": 3}), 0.8)
    assert json.dumps(again) == json.dumps(alert)  # deterministic
    low = builder.build(closing_on_lead(9.0, 60.0), episode(), 0.55)
    assert low["message"].startswith("Friendly reminder") and word_count(low["message"]) <= MAX_WORDS["low"]


# ---------------------------------------------------------------------------------------- llm backend


class _Scripted(BaseHTTPRequestHandler):
    script: list = []
    requests: list = []

    def do_POST(self):  # noqa: N802 (http.server API)
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        type(self).requests.append((self.path, body))
        kind, payload = type(self).script.pop(0)
        if kind == "sleep":
            time.sleep(payload)
            kind, payload = "reply", {"message": "late", "recommendations": []}
        if kind == "status":
            self.send_response(payload)
            self.end_headers()
            return
        raw = payload if kind == "raw" else json.dumps(
            {"choices": [{"message": {"role": "assistant", "content": json.dumps(payload)}}]}).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(raw)))
        self.end_headers()
        self.wfile.write(raw)

    def log_message(self, *args):
        pass


@pytest.fixture()
def llm_server():
    server = ThreadingHTTPServer(("127.0.0.1", 0), _Scripted)
    server.daemon_threads = True
    _Scripted.script, _Scripted.requests = [], []
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/v1", _Scripted
    server.shutdown()
    server.server_close()


def _llm_alert(url, truth=None, timeout_s=2.0):
    builder = AlertBuilder(RULES, LLMBackend(url, "scripted-model", timeout_s=timeout_s))
    return builder.build(truth or closing_on_lead(2.0, 40.0, lane_id=0), episode(params={"lanes_count": 3}), 0.8)


def test_llm_good_reply_is_used(llm_server):
    url, handler = llm_server
    handler.script.append(("reply", {"message": "Brake now, car ahead slowing.",
                                     "recommendations": ["brake", {"action": "keep_distance"}]}))
    alert = _llm_alert(url)
    assert alert["backend"] == "llm" and alert["fallback_reason"] is None
    assert alert["message"] == "Brake now, car ahead slowing." and alert["legality"]["passed"]
    assert [r["action"] for r in alert["recommendations"]] == ["brake", "keep_distance"]
    path, request = handler.requests[0]
    assert path == "/v1/chat/completions" and request["model"] == "scripted-model"
    assert json.loads(request["messages"][1]["content"])["risk"]["urgency"] == "high"


def test_llm_reply_in_code_fence_is_accepted(llm_server):
    url, handler = llm_server
    handler.script.append(("raw", json.dumps({"choices": [{"message": {"content": "```json\n" + json.dumps(
        {"message": "Brake now.", "recommendations": ["brake"]}) + "\n```"}}]}).encode()))
    alert = _llm_alert(url, truth=closing_on_lead(2.0, 40.0))
    assert (alert["backend"], alert["message"]) == ("llm", "Brake now.")
    scene = json.loads(handler.requests[0][1]["messages"][1]["content"])
    assert scene["road"] == {"ego_lane_id": 1, "lanes_count": 3, "left_line": "dashed", "right_line": "dashed",
                             "speed_limit_ms": 33.3}


def test_llm_illegal_suggestion_is_replaced_and_message_rewritten(llm_server):
    url, handler = llm_server
    handler.script.append(("reply", {"message": "Speed up and move left to pass.",
                                     "recommendations": [{"action": "accelerate", "target_speed_ms": 45.0}]}))
    alert = _llm_alert(url)
    assert alert["backend"] == "llm" and not alert["legality"]["passed"]
    verdicts = {(c["rule"], c["action"], c["verdict"]) for c in alert["legality"]["checks"]}
    assert ("speed_limit", "accelerate", "replaced") in verdicts
    assert ("no_solid_line_crossing", "change_lane_left", "dropped") in verdicts  # caught in the free text
    assert [r["action"] for r in alert["recommendations"]] == ["slow_down"]
    assert alert["legality"]["message_rewritten"] and "speed up" not in alert["message"].lower()


def test_llm_timeout_falls_back_to_template(llm_server):
    url, handler = llm_server
    handler.script.append(("sleep", 1.0))
    alert = _llm_alert(url, timeout_s=0.2)
    assert alert["backend"] == "template" and alert["fallback_reason"] == "timeout after 0.2 s"
    assert alert["message"] == AlertBuilder(RULES).build(
        closing_on_lead(2.0, 40.0, lane_id=0), episode(params={"lanes_count": 3}), 0.8)["message"]


@pytest.mark.parametrize("script, reason", [
    (("raw", b"{not json"), "malformed output: JSONDecodeError"),
    (("reply", {"message": "Brake.", "recommendations": ["teleport"]}), "malformed output: unknown action 'teleport'"),
    (("reply", {"message": "word " * 30, "recommendations": []}), "malformed output: 30 words, budget at high "
                                                                   "urgency is 14"),
    (("status", 500), "HTTP 500"),
])
def test_llm_bad_replies_fall_back_with_reason(llm_server, script, reason):
    url, handler = llm_server
    handler.script.append(script)
    alert = _llm_alert(url)
    assert (alert["backend"], alert["fallback_reason"]) == ("template", reason)


def test_llm_connection_refused_falls_back():
    alert = _llm_alert("http://127.0.0.1:9/v1", timeout_s=0.5)
    assert alert["backend"] == "template" and alert["fallback_reason"].startswith("connection failed")


# ---------------------------------------------------------------------------------------- observer


def test_alert_observer_pickles_and_alerts():
    observer = pickle.loads(pickle.dumps(AlertObserver("template", roads={"ccrs-v50-secret": {"lanes_count": 2}})))
    alert = observer.on_warning(episode(), closing_on_lead(1.0), 0.9)
    assert alert["urgency"] == "critical" and alert["message"] == "BRAKE NOW! Car ahead."
    with pytest.raises(InputError, match="--alert-llm-url"):
        AlertObserver("llm")


@pytest.mark.parametrize("kind", ["pedestrian", "cyclist"])
def test_alert_names_the_vulnerable_road_user(kind):
    """A pedestrian or cyclist stepping into the ego's path is named in the alert, and counts as vulnerable."""
    ego = body("ego", 0.0, speed_ms=11.0)
    vru = body("vru-1", 14.0, y_m=1.5, heading_rad=-1.5708, speed_ms=1.4, kind=kind, length_m=0.3, width_m=0.5)
    truth = at_step(ego, vru, gap_m=11.5, ttc_s=1.1, lead_id="vru-1")
    alert = AlertBuilder(RULES).build(truth, episode(family="cpna"), 0.9)
    assert kind in alert["message"].lower()
    assert assess(at_step(ego, vru, gap_m=11.5, ttc_s=9.0, lead_id="vru-1"), 0.6).urgency != "low"
