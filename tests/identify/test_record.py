"""heli identify's record checks: a bad record is one line naming what is wrong, exit 2, nothing written."""

from __future__ import annotations

import numpy as np
import pytest

from heli_cli.errors import KeyedError
from heli_cli.identify.record import check_record, read_record
from in_process import heli_main
from tests.identify.records import frames


def _good():
    return frames()[0].copy()


def _nan(f):
    f.loc[5, "pitch"] = np.nan
    return f


def _missing(f):
    return f.drop(columns="u_yaw")


def _backwards(f):
    f.loc[7, "t"] = f.loc[5, "t"]
    return f


def _uneven(f):
    f.loc[7, "t"] += 0.003
    return f


def _few(f):
    return f.head(50)


def _many(f):
    import pandas as pd

    from heli_cli.identify.record import MAX_SAMPLES

    n = MAX_SAMPLES + 1
    return pd.DataFrame({"t": np.arange(n) * 0.001, **{c: np.zeros(n) for c in ("pitch", "yaw", "u_pitch", "u_yaw")}})


def _text(f):
    f["yaw"] = f["yaw"].astype(object)
    f.loc[3, "yaw"] = "x"
    return f


BAD = {
    "nan": (_nan, "column pitch has NaN or inf at row 6"),
    "missing": (_missing, "missing column(s) u_yaw"),
    "backwards": (_backwards, "time column t does not increase at row 8"),
    "uneven": (_uneven, "uneven sample time: the step before row 8 is 0.013 s"),
    "few": (_few, "50 samples; at least 100 are needed"),
    "many": (_many, "200001 samples, more than the 200000 heli identify fits"),
    "text": (_text, "column yaw holds values that are not numbers"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_record_is_refused_by_name(case):
    spoil, message = BAD[case]
    with pytest.raises(KeyedError, match=r"^RECORD: r\.csv: ") as exc:
        check_record(spoil(_good()), "r.csv")
    assert message in str(exc.value)


def test_good_record_keeps_its_numbers(tmp_path):
    frame = _good()
    frame.to_csv(tmp_path / "r.csv", index=False)
    frame.to_parquet(tmp_path / "r.parquet")
    for name in ("r.csv", "r.parquet"):
        record = read_record(tmp_path / name)
        assert record.dt == pytest.approx(0.01, rel=1e-12)
        np.testing.assert_allclose(record.angles, frame[["pitch", "yaw"]].to_numpy(), rtol=1e-15)
        np.testing.assert_array_equal(record.voltages, frame[["u_pitch", "u_yaw"]].to_numpy())


@pytest.mark.parametrize("case", BAD)
def test_cli_bad_record_one_line_exit_2_nothing_written(tmp_path, case):
    spoil, message = BAD[case]
    spoil(_good()).to_csv(tmp_path / "r.csv", index=False)
    done = heli_main("identify", str(tmp_path / "r.csv"), "--out", str(tmp_path / "out"))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and message in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


def test_cli_bad_validation_record_is_named(tmp_path):
    _good().to_csv(tmp_path / "a.csv", index=False)
    _nan(_good()).to_csv(tmp_path / "b.csv", index=False)
    done = heli_main("identify", str(tmp_path / "a.csv"), "--out", str(tmp_path / "out"), "--validate",
                     str(tmp_path / "b.csv"))
    assert done.returncode == 2 and done.stderr.startswith("heli: error: --validate: b.csv: column pitch has NaN")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, message", [
    (["--fix", "X=1"], "--fix: unknown parameter 'X'; must be one of J_opp"),
    (["--fix", "J_opp"], "--fix: 'J_opp' is not KEY=VALUE"),
    (["--fix", "J_opp=-1"], "--fix J_opp: must be > 0, got -1"),
    (["--fix", "D_opp=nan"], "--fix D_opp: must be finite"),
    (["--free", "K_opp"], "--free: K_opp is free already"),
    (["--window", "0.02"], "--window: must be at least 4 sample times"),
    (["--window", "60"], "--window: must fit in the record"),
])
def test_cli_bad_option_is_named(tmp_path, args, message):
    _good().to_csv(tmp_path / "a.csv", index=False)
    done = heli_main("identify", str(tmp_path / "a.csv"), "--out", str(tmp_path / "out"), *args)
    assert done.returncode == 2 and message in done.stderr and done.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_cli_refuses_a_folder_it_did_not_make(tmp_path):
    _good().to_csv(tmp_path / "a.csv", index=False)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "notes.txt").write_text("mine")
    done = heli_main("identify", str(tmp_path / "a.csv"), "--out", str(tmp_path / "out"))
    assert done.returncode == 2 and "--out:" in done.stderr and "not an earlier heli identify output" in done.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["notes.txt"]
    assert (tmp_path / "out" / "notes.txt").read_text() == "mine"
