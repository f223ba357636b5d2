"""The MAT-file of a solution (Solution.to_mat) read back with scipy.io.loadmat."""

import numpy as np
import pytest

from conftest import bits

scipy_io = pytest.importorskip("scipy.io")


def test_mat_file_reads_back_with_scipy(py_solution, tmp_path):
    path = tmp_path / "solution.mat"
    py_solution.to_mat(path)
    m = scipy_io.loadmat(path)
    s = py_solution
    assert m["value"].shape == s.value.shape
    assert np.array_equal(bits(m["value"]), bits(s.value))
    assert m["policy"].dtype == np.int64 and np.array_equal(m["policy"], s.policy)
    for name, ax in zip(["soc", "m_fr_g", "p_fc_w"], s.axes):
        assert np.array_equal(m[name].ravel(), ax)
    assert np.array_equal(m["controls"].ravel(), s.controls)
    assert np.array_equal(m["operating_points"], s.operating_points)
    n_w = len(s.operating_points)
    t = m["transition"]
    assert t.shape == (n_w, n_w) and np.allclose(t.sum(axis=1), 1.0)
    ch = s.chain
    assert np.array_equal(m["chain_representatives"], ch.representatives)
    assert np.array_equal(m["chain_cells"].ravel(), ch.occupied)
    # The solver's matrix is the chain's over its occupied cells.
    dense = ch.transition_matrix()[np.ix_(ch.occupied, ch.occupied)]
    assert np.allclose(t, dense / dense.sum(axis=1, keepdims=True))
    assert m["delta"].item() == 0.95 and m["iterations"].item() == s.report["iterations"]
    assert str(m["method"][0]) == s.report["method"] == "policy_iteration"
    assert not list(tmp_path.glob(".*tmp*"))


def test_mat_file_into_a_missing_folder_is_an_os_error(py_solution, tmp_path):
    with pytest.raises(OSError):
        py_solution.to_mat(tmp_path / "no" / "such" / "dir" / "s.mat")


def test_cli_export_format_mat_equals_python(cli_solution, tmp_path):
    """`suav export --format mat` of a CLI solution folder reads back with scipy and holds
    the same value and policy as the folder loaded in Python."""
    from conftest import run_cli

    import suav

    out = tmp_path / "exp"
    run_cli("export", "--solution", str(cli_solution), "--format", "mat", "--out", str(out))
    m = scipy_io.loadmat(out / "solution.mat")
    s = suav.Solution.load(cli_solution)
    assert np.array_equal(bits(m["value"]), bits(s.value))
    assert np.array_equal(m["policy"], s.policy)
