"""Load + soak on loopback, small enough for the default suite (test_load_full.py: 32 x 200)."""

from serve_peers import assert_clean, run_load


def test_load_small_with_soak():
    report = run_load(clients=8, requests=25, soak_frames=24)
    print(f"8 x 25 requests in {report['elapsed_s']:.1f} s")
    assert_clean(report, 8, 25)
