"""drive_study.paper's numbers checked against closed forms: the SNR of synthetic currents with
known noise (whole periods, so the sums are exact), the window defaults, the 50 Hz fit, the
printed tables read back, the tolerances and the conclusions on hand-made tables."""
import math

import numpy as np
import pytest

from drive_study import paper

H = paper.H
PERIOD = int(round(1.0 / (paper.FREQUENCY * H)))   # 2000 samples per 50 Hz period


def tone(n, freq, amp, phase=0.0, h=H):
    return amp * np.sin(2.0 * math.pi * freq * np.arange(n) * h + phase)


def test_snr_of_a_reference_plus_an_orthogonal_tone_is_the_amplitude_ratio():
    """i_ref = A·sin(50 Hz), i = i_ref + B·sin(150 Hz) over whole periods: Σ i_ref² = N·A²/2,
    Σ e² = N·B²/2, so the SNR is 20·log10(A/B) (here 40 dB); the window is [k0, k1)."""
    n = 3 * PERIOD
    ref = tone(n, 50.0, 2.0)
    i = ref + tone(n, 150.0, 0.02)
    assert paper.snr_db(i, ref, 0, n) == pytest.approx(40.0, abs=1e-9)
    assert paper.snr_db(list(i), list(ref), 0, n) == pytest.approx(40.0, abs=1e-9)   # any sequence


def test_snr_window_defaults_are_k_start_to_the_end():
    """k0 defaults to K_START (20 000), k1 to the length: samples outside [K_START, n) — here a
    huge error before K_START — do not count; the value is the closed form of the window."""
    n = paper.K_START + 2 * PERIOD
    ref = tone(n, 50.0, 1.0)
    i = ref + tone(n, 250.0, 0.1)
    i[: paper.K_START] += 1e3                    # outside the default window
    assert paper.snr_db(i, ref) == pytest.approx(20.0, abs=1e-9)
    i2 = np.concatenate([i, [5.0]])              # k1 is the reference's length, not i's
    assert paper.snr_db(i2, ref) == pytest.approx(20.0, abs=1e-9)
    # an explicit window: the first K_START samples alone (error 1e3 + tone, reference rms 1/√2)
    e = i[:PERIOD] - ref[:PERIOD]
    want = 10 * math.log10(np.sum(ref[:PERIOD] ** 2) / np.sum(e ** 2))
    assert paper.snr_db(i, ref, 0, PERIOD) == pytest.approx(want, rel=1e-12)


def test_snr_with_the_fundamental_removed_leaves_the_noise():
    """An error of a 50 Hz sine (any phase), a mean and a 150 Hz tone over whole periods: the
    least-squares fit removes the 50 Hz part and the mean exactly, the SNR is that of the tone
    alone, 20·log10(A/B); without the removal all three count."""
    n = paper.K_START + 2 * PERIOD
    ref = tone(n, 50.0, 3.0)
    err50, tone150 = tone(n, 50.0, 0.5, phase=0.7) + 0.2, tone(n, 150.0, 0.03)
    i = ref + err50 + tone150
    assert paper.snr_db(i, ref, remove_fundamental=True) == pytest.approx(40.0, abs=1e-6)
    total = (0.5 ** 2 / 2 + 0.2 ** 2 + 0.03 ** 2 / 2) * 2 * PERIOD
    want = 10 * math.log10(3.0 ** 2 / 2 * 2 * PERIOD / total)
    assert paper.snr_db(i, ref) == pytest.approx(want, abs=1e-9)
    # explicit window and a non-default step and frequency: 60 Hz sampled at h = 1/12 kHz
    h, f, per = 1.0 / 12e3, 60.0, 200
    ref60 = tone(4 * per, f, 1.0, h=h)
    i60 = ref60 + tone(4 * per, f, 0.3, phase=1.1, h=h) + tone(4 * per, 3 * f, 0.01, h=h)
    assert paper.snr_db(i60, ref60, per, 3 * per, remove_fundamental=True, h=h, frequency=f) == \
        pytest.approx(40.0, abs=1e-6)


def test_fundamental_basis_on_quarter_period_samples():
    """h = 1/(4·50 Hz): ωt = k·π/2, so the columns are cos = 1, 0, −1, 0, …, sin = 0, 1, 0, −1,
    …, and ones, for k in [k0, k1)."""
    a = paper.fundamental_basis(1, 6, h=1.0 / 200.0)
    want = np.array([[0, 1, 1], [-1, 0, 1], [0, -1, 1], [1, 0, 1], [0, 1, 1]], dtype=float)
    np.testing.assert_allclose(a, want, atol=1e-12)
    b = paper.fundamental_basis(2, 4, h=1e-3, frequency=125.0)      # ωh = π/4
    s = math.sqrt(0.5)
    np.testing.assert_allclose(b, [[0, 1, 1], [-s, s, 1]], atol=1e-12)
    c = paper.fundamental_basis(0, 3)                                # defaults: H, 50 Hz
    w = 2 * math.pi * 50.0 * H
    np.testing.assert_allclose(c, [[math.cos(k * w), math.sin(k * w), 1.0] for k in range(3)], rtol=1e-15)


def test_paper_tables_read_as_printed():
    """paper/tables.csv in the order of DESIGNS (rows) and SLIPS (columns): corners and the
    cells the report quotes, as printed in the paper."""
    t = paper.read_paper_tables()
    assert set(t) == {"I", "II"} and t["I"].shape == t["II"].shape == (4, 3)
    assert (t["I"][0, 0], t["I"][0, 2], t["I"][3, 0], t["I"][3, 2], t["I"][1, 1]) == (24.72, 35.13, 29.45, 39.67, 33.98)
    assert (t["II"][0, 0], t["II"][0, 2], t["II"][1, 2], t["II"][3, 2], t["II"][2, 1]) == (25.87, 36.39, 35.39, 38.21, 32.67)
    np.testing.assert_array_equal(paper.PAPER_TABLE1, t["I"])
    np.testing.assert_array_equal(paper.PAPER_TABLE2, t["II"])


def _csv(rows, comment=True):
    head = ["# a comment line, skipped"] if comment else []
    return "\n".join(head + ["table,design,slip,snr_db"] + [f"{t},{d},{s},{v}" for t, d, s, v in rows]) + "\n"


def test_paper_tables_from_a_small_csv_and_an_incomplete_one(tmp_path):
    """Each row lands at (design index, slip index) with its value; a missing cell is refused
    with the table named."""
    rows = [(t, k, s, 100 * (t == "II") + 10 * i + j) for t in ("II", "I")
            for i, (k, _, _) in enumerate(paper.DESIGNS) for j, s in enumerate(paper.SLIPS)]
    p = tmp_path / "t.csv"
    p.write_text(_csv(rows[::-1]), encoding="utf-8")
    t = paper.read_paper_tables(p)
    want = np.add.outer(10 * np.arange(4), np.arange(3)).astype(float)
    np.testing.assert_array_equal(t["I"], want)
    np.testing.assert_array_equal(t["II"], want + 100)
    for table in ("I", "II"):
        p.write_text(_csv([r for r in rows if not (r[0] == table and r[1] == "delsig" and r[2] == 0.2)]))
        with pytest.raises(ValueError, match=f"Table {table} is incomplete"):
            paper.read_paper_tables(p)


def test_design_params_and_table2_tolerances():
    assert paper.design_params("delsig") == {"ntf_design": "delsig"}
    assert paper.design_params("motor_fir_0.2") == {"ntf_design": "motor_fir", "design_slip": 0.2}
    tol = [[paper.paper_tolerance_table2(i, j) for j in range(3)] for i in range(4)]
    assert tol == [[0.1] * 3, [0.25, 0.25, 0.6], [0.25] * 3, [0.25] * 3]


T1_OK = np.array([[20.0, 25.0, 30.0], [24.0, 28.0, 33.5], [23.5, 29.0, 34.0], [23.0, 28.5, 35.0]])
T2_OK = np.array([[25.0, 30.0, 36.0], [26.0, 31.0, 35.5], [26.2, 31.5, 37.0], [26.21, 31.6, 37.5]])


def test_conclusions_on_a_table_that_meets_them():
    """Every criterion passes; the details name the best row and the smallest margins (by hand:
    Table I margins ≥ 3.0 (row 4, σ=0.043), Table II at σ=0.043: 1.0, at σ=0.2: 1.0)."""
    out = paper.conclusions(T1_OK, T2_OK)
    assert [c[0] for c in out] == ["I"] * 4 + ["II"] * 5
    assert all(c[2] for c in out), [c for c in out if not c[2]]
    assert out[0][1] == "σ=0.043: best of rows 2–4 is on the diagonal (row 2)"
    assert out[2][1] == "σ=0.6: best of rows 2–4 is on the diagonal (row 4)"
    assert [c[3] for c in out[:3]] == ["best is row 2 (24.00 dB)", "best is row 3 (29.00 dB)", "best is row 4 (35.00 dB)"]
    assert out[3] == ("I", "every optimized NTF beats the standard NTF by ≥ 3 dB in every column", True,
                      "smallest margin 3.00 dB")
    assert out[4] == ("II", "σ=0.043: every optimized NTF beats the standard NTF by ≥ 0.8 dB", True,
                      "smallest margin 1.00 dB")
    assert out[5][1:] == ("σ=0.2: every optimized NTF beats the standard NTF by ≥ 0.8 dB", True, "smallest margin 1.00 dB")
    assert out[6] == ("II", "σ=0.043: the σ_design=0.6 NTF is best (within 0.05 dB)", True,
                      "26.21 dB, 0.00 dB below the column's best")
    assert out[8][1] == "σ=0.6: the σ_design=0.6 NTF is best (within 0.05 dB)"


def test_conclusions_fail_where_the_hand_made_table_breaks_them():
    t1 = T1_OK.copy()
    t1[2, 0] = 24.5          # σ=0.043: row 3 beats the diagonal row 2
    t1[1, 1] = 27.99         # margin 2.99 dB < 3
    t2 = T2_OK.copy()
    t2[1, 1] = 30.79         # σ=0.2: margin 0.79 < 0.8
    t2[2, 2] = 37.56         # σ=0.6: row 4 0.06 dB below the best
    out = paper.conclusions(t1, t2)
    passed = [c[2] for c in out]
    assert passed == [False, True, True, False, True, False, True, True, False]
    assert out[0][3] == "best is row 3 (24.50 dB)"
    assert out[3][3] == "smallest margin 2.99 dB"
    assert out[5][3] == "smallest margin 0.79 dB"
    assert out[8][3] == "37.50 dB, 0.06 dB below the column's best"
    # exactly at the thresholds (differences exact in binary): 3 dB, 0.8 dB and 0.05 dB pass
    t1b, t2b = T1_OK.copy(), T2_OK.copy()
    t1b[1:, 0] = 23.0                          # margins exactly 3; ties: the first row, the diagonal
    t2b[:, 0] = [0.25, 1.05, 1.05, 1.3]        # margins 0.8 (1.05 − 0.25 == 0.8 in binary)
    t2b[2:, 2] = [37.5, 37.45]                 # gap 0.05 (37.5 − 37.45 ≤ 0.05 in binary)
    assert 1.05 - 0.25 == 0.8 and 37.5 - 37.45 <= 0.05
    out = paper.conclusions(t1b, t2b)
    assert out[0][2] and out[3][2] and out[4][2] and out[8][2], out
    assert paper.conclusions(None, None) == []
    assert [c[0] for c in paper.conclusions(T1_OK, None)] == ["I"] * 4
    assert [c[0] for c in paper.conclusions(None, T2_OK)] == ["II"] * 5


def test_observations_on_hand_made_tables():
    """The σ_design=0.043 row against the standard at σ=0.6, and the columns whose best of rows
    2–4 is off the diagonal."""
    out = paper.observations(T2_OK)
    assert out[0] == ("σ_design=0.043 NTF is worse than the standard NTF at σ=0.6 (paper's ✗: 35.39 vs 36.39)",
                      True, "ours 35.50 vs 36.00 dB (-0.50 dB)")
    assert out[1] == ("the best of rows 2–4 is no longer on the diagonal in some column", True,
                      "off-diagonal columns: σ=0.043, σ=0.2")
    diag = np.array([[1.0, 1.0, 1.0], [3.0, 2.0, 2.0], [2.0, 3.0, 2.0], [2.0, 2.0, 3.0]])
    out = paper.observations(diag)
    assert out[0] == (out[0][0], False, "ours 2.00 vs 1.00 dB (+1.00 dB)")
    assert out[1][1:] == (False, "off-diagonal columns: none")
    equal = diag.copy()
    equal[1, 2] = 1.0
    assert not paper.observations(equal)[0][1]            # equal is not worse


def test_conclusion_and_observation_thresholds_hold_exactly():
    """A gap of exactly 0.05 dB (binary exact: 0.05 − 0) still counts as best; one off-diagonal
    column is enough for the observation."""
    t2 = T2_OK.copy()
    t2[:, 2] = [0.0, 0.0, 0.05, 0.0]
    assert float(np.max(t2[:, 2]) - t2[3, 2]) == 0.05
    assert paper.conclusions(None, t2)[-1][2]
    one_off = np.array([[1.0, 1.0, 1.0], [3.0, 2.0, 2.0], [2.0, 1.5, 2.0], [2.0, 3.0, 3.0]])
    out = paper.observations(one_off)
    assert out[1][1:] == (True, "off-diagonal columns: σ=0.2")
