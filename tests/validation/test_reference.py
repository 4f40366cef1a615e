import shutil

import numpy as np
import pytest

from sphval.validation import reference as R

ALL = [
    "martin-moyce-table2",
    "martin-moyce-fig3-long",
    "martin-moyce-lethe",
    "martin-moyce-koshizuka-oka",
    "martin-moyce-table6-height",
    "yeh-petroff-force",
    "yeh-petroff-velocity",
]


def test_registry_names():
    assert set(ALL) <= set(R.list_references())
    assert R.PRIMARY_FRONT_REFERENCE == "martin-moyce-table2"


@pytest.mark.parametrize("name", ALL)
def test_load_every_series(name):
    s = R.load_reference(name)
    assert s.name == name
    assert s.x.shape == s.y.shape and s.x.size > 5
    assert np.all(np.isfinite(s.x)) and np.all(np.isfinite(s.y))
    assert s.path is not None and s.path.is_file()
    # header lines kept verbatim, all of them
    raw = [ln.rstrip("\r\n") for ln in s.path.read_text(encoding="utf-8").splitlines()]
    assert s.header == [ln for ln in raw if ln.startswith("#")]
    assert s.source


def test_table2_anchors():
    s = R.load_reference("martin-moyce-table2")
    assert (s.quantity, s.x_name, s.y_name) == ("front", "T", "Z")
    assert s.n2 == 2.0
    assert s.a_m == pytest.approx(0.05715)
    Z = np.interp([1.0, 2.0, 3.0], s.x, s.y)
    np.testing.assert_allclose(Z, [1.32, 2.35, 3.70], atol=0.01)
    assert s.x.size == 15 and s.x[-1] == pytest.approx(3.33)


def test_koshizuka_oka_uses_T_Z_columns():
    s = R.load_reference("martin-moyce-koshizuka-oka")
    assert (s.x_name, s.y_name) == ("T", "Z")
    assert s.x[0] == pytest.approx(0.4076)
    assert s.y[0] == pytest.approx(1.128)


def test_front_transcriptions_agree():
    # README: the transcriptions agree within a few hundredths in T and Z; a loader that
    # swapped or mis-read columns would be off by far more than 0.1 in Z.
    base = R.load_reference("martin-moyce-table2")
    for name in ("martin-moyce-lethe", "martin-moyce-koshizuka-oka", "martin-moyce-fig3-long"):
        s = R.load_reference(name)
        inside = (s.x >= base.x.min()) & (s.x <= base.x.max())
        assert inside.sum() >= 4, name
        Z_base = np.interp(s.x[inside], base.x, base.y)
        assert np.max(np.abs(Z_base - s.y[inside])) < 0.1, name


def test_height_and_yeh_petroff_axes():
    h = R.load_reference("martin-moyce-table6-height")
    assert (h.quantity, h.x_name, h.y_name) == ("height", "tau", "H")
    assert (h.x[0], h.y[0]) == (0.56, 0.94)
    f = R.load_reference("yeh-petroff-force")
    assert (f.quantity, f.x_name, f.y_name, f.n2) == ("force", "t_s", "F_N", None)
    assert 25 < f.y.max() < 40
    v = R.load_reference("yeh-petroff-velocity")
    assert (v.quantity, v.x_name, v.y_name) == ("velocity", "t_s", "u_m_per_s")


def test_citation():
    assert "10.1098/rsta.1952.0006" in R.citation("martin-moyce-table2")
    assert "Ocellaris" in R.citation("martin-moyce-table2")
    assert "Yeh" in R.citation("yeh-petroff-force")


def test_unknown_reference():
    with pytest.raises(R.UnknownReferenceError, match="known references"):
        R.load_reference("martin-moyce-table99")
    with pytest.raises(KeyError):
        R.citation("nope")


def test_check_conventions():
    s = R.load_reference("martin-moyce-table2")
    R.check_conventions(s, 2.0)
    R.check_conventions(s, 2.08)  # within 5 %
    with pytest.raises(R.ReferenceMismatchError, match="n\\^2"):
        R.check_conventions(s, 1.0)  # H/a = 1 vs n^2 = 2 data
    with pytest.raises(ValueError):
        R.check_conventions(s, 2.2)
    R.check_conventions(s, 2.2, tol=0.2)
    with pytest.raises(R.ReferenceMismatchError):
        R.check_conventions(R.load_reference("yeh-petroff-force"), 2.0)


def test_data_dir_env_override(tmp_path, monkeypatch):
    src = R.data_dir() / "martin_moyce_1952" / "front_n2-2_table2.csv"
    dst = tmp_path / "martin_moyce_1952"
    dst.mkdir()
    text = src.read_text(encoding="utf-8").replace("3.33,4.11", "3.33,9.99")
    (dst / "front_n2-2_table2.csv").write_text(text, encoding="utf-8")
    monkeypatch.setenv("SPHVAL_DATA", str(tmp_path))
    s = R.load_reference("martin-moyce-table2")
    assert s.y[-1] == pytest.approx(9.99)
    assert s.path.parent.parent == tmp_path.resolve()
    with pytest.raises(FileNotFoundError):
        R.load_reference("martin-moyce-lethe")
    monkeypatch.delenv("SPHVAL_DATA")
    assert R.load_reference("martin-moyce-table2").y[-1] == pytest.approx(4.11)
    shutil.rmtree(dst)
