"""What the page shows beside the rows it concerns: a contraction the recording cut is marked
in its own row, an effort after the set in its own, and each set gives the patient's variation
between repetitions (the CVs of the correction's summary, independent of the bounds) in the
joint's words. Read from the HTML with the standard library's parser."""

from __future__ import annotations

from html.parser import HTMLParser

from isocorrect.correct.pipeline import correct_file
from isocorrect.correct.settings import settings_from_values
from isocorrect.report.session import write_reports

SETTINGS = dict(E=0.05, phi_deg=90, arm_length_cm=40)


class _Tables(HTMLParser):
    """The cells of the tables with an id, row by row."""

    def __init__(self):
        super().__init__()
        self.tables: dict[str, list[list[str]]] = {}
        self._id = None
        self._row = None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table" and a.get("id"):
            self._id = a["id"]
            self.tables[self._id] = []
        elif tag == "tr" and self._id:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[self._id].append(self._row)
            self._row = None
        elif tag == "table":
            self._id = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def _page(path, tmp_path):
    settings = settings_from_values(**SETTINGS)
    [page] = write_reports([path], settings, tmp_path)
    p = _Tables()
    p.feed(page.read_text(encoding="utf-8"))
    return p.tables, correct_file(path, settings)


def test_the_cut_contraction_is_marked_in_its_row(real_data, tmp_path):
    tables, res = _page(real_data / "cybex" / "Tim 10_59_09 AM 70 5 Left 0.csv", tmp_path)
    reps = tables["reps"][1:]
    marked = [r[0] for r in reps if "cut by the recording" in r[0]]
    cut = [w.value for w in res.summary["warnings"] if w.code == "segment.contraction_cut"]
    assert marked == [f"{cut[0]} (cut by the recording's window: see the warning)"]
    # an isometric set lists its contractions' variation, in the knee's words
    sets = tables["sets"]
    cv_col = sets[0].index("CV peak %")
    [iso] = [r for r in res.summary["variation"] if r["phase"] == "iso"]
    assert sets[1][0] == "extension iso" and sets[1][2] == "5"
    assert float(sets[1][cv_col]) == round(iso["peak_torque_cv_pct"], 1)


def test_each_set_gives_its_cv_and_the_effort_after_it_its_own_row(real_data, tmp_path):
    tables, res = _page(real_data / "contrex" / "CTM388.CTM", tmp_path)
    sets = tables["sets"]
    head = sets[0]
    by_words = {r[0]: r for r in sets[1:]}
    assert set(by_words) == {"extension con", "flexion con"}
    for st in res.summary["sets"]:
        words = {"ccw": "extension", "cw": "flexion"}[st["torque_direction"]]
        row = by_words[f"{words} {st['phase']}"]
        assert row[head.index("reps")] == "20"
        assert float(row[head.index("CV peak %")]) == round(st["peak_torque_cv_pct"], 1)
        assert float(row[head.index("CV work %")]) == round(st["work_cv_pct"], 1)
    assert sum("(after the set)" in r[0] for r in tables["reps"][1:]) == 1
