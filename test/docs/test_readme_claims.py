"""What the documentation says about the offline command line is what the commands do.

Each test reads the documents' own words (the key lists of ``docs/offline.md``, the
scenario list of ``docs/parameters.md``, the generated section of
``docs/reproduction.md``) and checks them against the command's output, so the
documentation and the code cannot drift apart silently:

* ``simulate --json`` writes exactly the keys the documentation lists, ``--out`` an .npz
  with the signal names it names (and the simulator's full set);
* ``check-gains --json -`` prints only the JSON of :func:`check_gains`, whose Lemma 3
  verdicts are the documented ones (the paper's gains violate it, the SPR variant not);
* ``scenarios`` lists every scenario file, the ones the documentation names, none invalid;
* ``reproduce``'s generated section equals docs/reproduction.md's, character for character
  (``ums-control reproduce --readme`` would leave the file unchanged). Whoever changes
  gains or metrics regenerates it with
  ``ums-control reproduce --readme docs/reproduction.md``.

The Monte Carlo module has no command of its own and is being rewritten (onto
Dask); its benchmark figure comes from ``ums-control benchmark``, not tested here.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from _repo import REPO

from ums_control import cli
from ums_control.analysis.run_json import META_KEYS, jsonable
from ums_control.config import available_scenarios, load_scenario
from ums_control.core.gain_analysis import check_gains
from ums_control.core.sim_result import (
    FJM_ESTIMATE_NAMES,
    FJM_REFERENCE_NAMES,
    FJM_STATE_NAMES,
    USV_STATE_NAMES,
    SimResult,
)

OFFLINE = (REPO / "docs" / "offline.md").read_text(encoding="utf-8")
PARAMETERS = (REPO / "docs" / "parameters.md").read_text(encoding="utf-8")


def _paragraph(start: str, doc: str = OFFLINE) -> str:
    """The paragraph of ``doc`` that begins with ``start`` (up to the next blank line)."""
    i = doc.index(start)
    end = doc.find("\n\n", i)
    return doc[i : end if end >= 0 else len(doc)]


def _ticked(text: str) -> list[str]:
    return re.findall(r"`([^`]+)`", text)


def _json_keys_in_readme() -> dict[str, list[str]]:
    """The keys of ``simulate --json`` as docs/offline.md lists them, per model."""
    text = " ".join(_paragraph("`simulate` follows the discrete-time scheme").split())
    fjm = text[text.index("(FJM:") : text.index("; USV:")]
    usv = text[text.index("; USV:") : text.index("; plus ")]
    plus = text[text.index("; plus ") : text.index(")", text.index("; plus "))]
    meta = [w.strip() for w in plus.removeprefix("; plus ").replace(" and ", ", ").split(",")]
    return {"fjm": _ticked(fjm) + meta, "usv": _ticked(usv) + meta}


def _simulate(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    assert cli.main(["simulate", *args, "-q", "--json", "-"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize(
    ("scenario", "model"), [("fjm_pbsmo_pbhsmc", "fjm"), ("usv_pbhsmc", "usv")]
)
def test_simulate_json_has_the_readme_keys(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, scenario: str, model: str
) -> None:
    listed = _json_keys_in_readme()[model]
    assert set(META_KEYS) <= set(listed), listed  # the documented "plus ..." list
    out = tmp_path / "run.npz"
    data = _simulate(capsys, scenario, "--duration", "0.2", "--out", str(out))
    assert list(data) == listed
    assert data["scenario"] == scenario and data["duration"] == 0.2 and data["dt"] == 0.001
    run = SimResult.load_npz(out)
    assert run.model == model and len(run["t"]) == 201
    names = (
        [*FJM_STATE_NAMES, *FJM_ESTIMATE_NAMES, *FJM_REFERENCE_NAMES, "u", "u_raw", "S"]
        if model == "fjm"
        else [*USV_STATE_NAMES, "tau_u", "tau_r", "x_d", "y_d"]
    )
    assert set(names) <= set(run.signals), sorted(run.signals)
    if model == "fjm":  # the names the documentation gives as examples
        example = _paragraph("`simulate` follows the discrete-time scheme")
        named = _ticked(example[example.index("self-describing names") :])
        assert {"q_l", "q_l_hat", "u", "S"} <= set(named) <= set(run.signals), named


def test_check_gains_json_is_the_analysis(capsys: pytest.CaptureFixture[str]) -> None:
    """``--json -`` prints the JSON of check_gains and nothing else; Lemma 3 verdicts."""
    reports = {}
    for name, status in (("fjm_pbsmo_pbhsmc", 1), ("fjm_pbsmo_pbhsmc_spr", 0), ("usv_pbhsmc", 0)):
        assert cli.main(["check-gains", name, "--json", "-"]) == status  # 1: overall FAIL
        reports[name] = json.loads(capsys.readouterr().out)  # only JSON on stdout
        assert reports[name] == jsonable(check_gains(load_scenario(name).scenario)), name
        assert reports[name]["scenario"] == name
    # docs/reproduction.md, deviation 6: the paper's gains violate Lemma 3, the SPR file not
    paper = reports["fjm_pbsmo_pbhsmc"]["spr"]
    assert paper["satisfied"] is False and paper["channels"] == [False, False]
    assert "0.88" in paper["conditions"][0] and "0.28" in paper["conditions"][1]
    assert reports["fjm_pbsmo_pbhsmc_spr"]["spr"]["satisfied"] is True
    # without --json the same analysis is printed as text
    assert cli.main(["check-gains", "fjm_pbsmo_pbhsmc"]) == 1  # the same FAIL verdict
    text = capsys.readouterr().out
    assert text.startswith("scenario fjm_pbsmo_pbhsmc (") and "Lemma 3" in text


def test_check_gains_model_error_option(capsys: pytest.CaptureFixture[str]) -> None:
    """``--model-error REL`` sets the model-error estimates; a value outside (0, 1) is refused."""
    assert cli.main(["check-gains", "fjm_tuned", "--model-error", "0.1", "--json", "-"]) == 0
    report = json.loads(capsys.readouterr().out)
    scenario = load_scenario("fjm_tuned").scenario
    assert report == jsonable(check_gains(scenario, model_rel=0.1))
    assert {q: e["rel"] for q, e in report["model_error"].items()} == {"m": 0.1, "K": 0.1}
    for bad in ("0", "1.5", "nan", "ten"):
        with pytest.raises(SystemExit) as exc:
            cli.main(["check-gains", "fjm_tuned", "--model-error", bad])
        assert exc.value.code == 2
        assert "--model-error" in capsys.readouterr().err


def test_scenarios_lists_every_file_the_docs_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["scenarios"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    listed = {row[0]: row for row in rows}
    assert sorted(listed) == available_scenarios()
    assert {p.stem for p in (REPO / "config").glob("*.yaml")} <= set(listed)
    for name, row in listed.items():
        assert row[1] in ("fjm", "usv", "class1") and "INVALID" not in row, row
        assert row[1] == load_scenario(name).model
    paragraph = _paragraph("Scenario files (`config/`", PARAMETERS)
    stems = r"(fjm|usv|twomass|tora|ballbeam)_\w+"
    named = {t for t in _ticked(paragraph) if re.fullmatch(stems, t)}
    assert named == set(listed), (sorted(named), sorted(listed))


def test_reproduce_leaves_its_document_unchanged(tmp_path: Path) -> None:
    """docs/reproduction.md's tables are what ``reproduce`` measures today.

    A change of gains, scenarios or metrics that is not followed by
    ``ums-control reproduce --readme docs/reproduction.md`` fails here.
    """
    from ums_control.analysis.reproduce import BEGIN, END, reproduction_markdown
    from ums_control.analysis.sections import update_section

    doc = (REPO / "docs" / "reproduction.md").read_text(encoding="utf-8")
    assert BEGIN in doc  # the marker names the command that regenerates it
    copy = tmp_path / "reproduction.md"
    copy.write_text(doc, encoding="utf-8")
    update_section(copy, reproduction_markdown(), BEGIN, END)
    new = copy.read_text(encoding="utf-8")
    if new != doc:
        start = doc.index(BEGIN.split(" (")[0])
        old_lines = doc[start : doc.index(END)].splitlines()
        new_lines = new[start : new.index(END)].splitlines()
        diff = [f"- {a}\n+ {b}" for a, b in zip(old_lines, new_lines) if a != b]
        pytest.fail(
            "docs/reproduction.md's section differs from `ums-control reproduce` "
            "(run `ums-control reproduce --readme docs/reproduction.md`); first changes:\n"
            + "\n".join(diff[:5] or ["(lines added or removed)"])
        )
