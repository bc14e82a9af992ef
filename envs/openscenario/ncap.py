"""Which Euro NCAP test an imported scenario is: its family and the KPI that scores it.

The KPI names are those of :class:`envs.scenario.NcapExpect` (the official 2026 rating code's per test class;
``testbed.scoring.FAMILY_NCAP_KPI`` holds the same for our families, and a test checks that both agree).
"""

from __future__ import annotations

import re

NCAP_TESTS: dict[str, tuple[str, str, str]] = {
    "ccrs": ("CCRs", "ccrs", "v_rel_impact"),
    "ccrm": ("CCRm", "ccrm", "v_rel_impact"),
    "ccrb": ("CCRb", "ccrb", "v_rel_impact"),
    "ccftap": ("CCFtap", "crossing", "v_impact"),
    "cccscp": ("CCCscp", "crossing", "v_impact"),
    "ccfhos": ("CCFhos", "ccfhos", "v_reduction"),
    "ccfhol": ("CCFhol", "ccfhol", "v_reduction"),
    "cpna": ("CPNA", "cpna", "v_rel_impact"),
    "cpfa": ("CPFA", "cpfa", "v_rel_impact"),
    "cpnco": ("CPNCO", "cpnco", "v_rel_impact"),
    "cpla": ("CPLA", "cpla", "v_rel_impact"),
    "cbna": ("CBNA", "cbna", "v_rel_impact"),
    "cbnao": ("CBNAO", "cbnao", "v_rel_impact"),
    "cbfa": ("CBFA", "cbfa", "v_rel_impact"),
    "cbla": ("CBLA", "cbla", "v_rel_impact"),
    "cmrs": ("CMRs", "cmrs", "v_rel_impact"),
    "cmrb": ("CMRb", "cmrb", "v_rel_impact"),
}
"""Lower-case Euro NCAP test name → (its spelling, our family, Euro NCAP 2026 KPI)."""
_NAME = re.compile(r"(?<![A-Za-z])(CCRs|CCRm|CCRb|CCFtap|CCCscp|CCFhos|CCFhol|CPNCO|CPNA|CPFA|CPLA|CBNAO|CBNA|CBFA|"
                   r"CBLA|CMRs|CMRb)(?![a-z])", re.IGNORECASE)


def find_test(texts: list[str]) -> str | None:
    """The first Euro NCAP test name (lower case) found in ``texts`` (parameter values, then file names)."""
    for text in texts:
        m = _NAME.search(text)
        if m:
            return m.group(1).lower()
    return None


def classify(test: str | None, protocol_2026: bool) -> tuple[str, str, str] | None:
    """(label, family, kpi) of a test name; CCRb of the 2026 protocol is our ``ccrb2026`` family."""
    if test is None or test not in NCAP_TESTS:
        return None
    label, family, kpi = NCAP_TESTS[test]
    if test == "ccrb" and protocol_2026:
        family = "ccrb2026"
    return label, family, kpi
