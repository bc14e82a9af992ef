"""``junit.xml`` for CI: one ``<testsuite>`` per scenario suite, one ``<testcase>`` per episode.

A failed expectation is a ``<failure>`` whose message lists every reason; an episode that raised is an
``<error>`` with its traceback; each NHTSA FCW verdict is one more testcase (``classname SUITE.nhtsa_fcw``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from testbed.results import atomic_write


def _fmt(value: Any, unit: str = "") -> str:
    return "-" if value is None else (f"{value:.3f}{unit}" if isinstance(value, float) else f"{value}{unit}")


def _episode_case(parent: ET.Element, e: Mapping[str, Any]) -> tuple[int, int]:
    case = ET.SubElement(parent, "testcase", classname=f"{e['suite']}.{e['family']}", name=e["episode_id"])
    if e.get("status") != "ok":
        err = ET.SubElement(case, "error", message=e.get("error") or "error", type="error")
        err.text = e.get("traceback", "")
        return 0, 1
    ET.SubElement(case, "system-out").text = (
        f"seed={e['seed']} collision={e['collision']} baseline_collision={e['baseline']['collision']} "
        f"impact_speed_ms={_fmt(e['impact_speed_ms'])} first_warning_time_s={_fmt(e['first_warning_time_s'])} "
        f"ttc_at_warning_s={_fmt(e['ttc_at_warning_s'])} warning_lead_s={_fmt(e['warning_lead_s'])} "
        f"min_gap_m={_fmt(e['min_gap_m'])} ncap_points={_fmt(e['ncap_points'])}"
    )
    if e["passed"]:
        return 0, 0
    failure = ET.SubElement(case, "failure", message="; ".join(e["failures"]), type="expect")
    failure.text = "\n".join(e["failures"])
    return 1, 0


def junit_tree(doc: Mapping[str, Any]) -> ET.ElementTree:
    """The JUnit XML tree of a results document."""
    root = ET.Element("testsuites", name=f"testbed {doc['policy']} / {doc['anticipator']}")
    totals = [0, 0, 0]
    fcw = doc["summary"]["nhtsa_fcw"]
    for suite in dict.fromkeys(e["suite"] for e in doc["episodes"]):
        node = ET.SubElement(root, "testsuite", name=suite)
        counts = [0, 0, 0]
        for e in (e for e in doc["episodes"] if e["suite"] == suite):
            failed, errored = _episode_case(node, e)
            counts = [counts[0] + 1, counts[1] + failed, counts[2] + errored]
        for v in (v for v in fcw if v["suite"] == suite):
            case = ET.SubElement(node, "testcase", classname=f"{suite}.nhtsa_fcw", name=f"{v['scenario_id']} nhtsa-fcw")
            counts[0] += 1
            if not v["passed"]:
                reason = (f"warning TTC >= {v['ttc_s']:g} s in {v['met']} of {v['trials']} trials, "
                          f"need {v['required']}")
                ET.SubElement(case, "failure", message=reason, type="nhtsa_fcw").text = reason
                counts[1] += 1
        node.set("tests", str(counts[0]))
        node.set("failures", str(counts[1]))
        node.set("errors", str(counts[2]))
        node.set("skipped", "0")
        totals = [a + b for a, b in zip(totals, counts)]
    root.set("tests", str(totals[0]))
    root.set("failures", str(totals[1]))
    root.set("errors", str(totals[2]))
    ET.indent(root)
    return ET.ElementTree(root)


def write_junit(doc: Mapping[str, Any], path: Path) -> Path:
    """Write ``junit.xml`` atomically."""
    tree = junit_tree(doc)
    data = ET.tostring(tree.getroot(), encoding="utf-8", xml_declaration=True) + b"\n"  # type: ignore[arg-type]  # the tree has its root
    atomic_write(Path(path), data)
    return Path(path)
