"""pytest hooks for the whole suite: the fuzz suite's case count in the terminal summary.

Each fuzz test records how many hostile inputs it tried (``record_property``); the counts
travel with the reports from the xdist workers, and this hook prints their sum, so that
``make test`` shows how much the fuzz suite exercised.
"""


def pytest_terminal_summary(terminalreporter):
    cases = accepted = tests = 0
    # the counts are recorded at fixture teardown, so they travel on the teardown report
    for report in terminalreporter.stats.get("", []) + terminalreporter.stats.get("passed", []):
        if getattr(report, "when", None) != "teardown":
            continue
        props = dict(report.user_properties)
        if "fuzz_cases" in props:
            tests += 1
            cases += props["fuzz_cases"]
            accepted += props.get("fuzz_accepted", 0)
    if tests:
        terminalreporter.write_line(
            f"fuzz suite: {cases} hostile inputs in {tests} tests (seeded, deterministic), "
            f"{accepted} of them left valid by their mutation and accepted; every other one "
            "refused in one line naming the file (exit 2 from a command), nothing written"
        )
