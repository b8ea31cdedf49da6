"""The full load test (label slow): 32 concurrent openpi clients x 200 requests, three
224x224x3 images each, with malformed and truncated frames mixed in."""

from serve_peers import assert_clean, run_load


def test_load_32_clients_x_200_with_soak():
    report = run_load(clients=32, requests=200, soak_frames=200)
    print(f"32 x 200 requests in {report['elapsed_s']:.1f} s")
    assert_clean(report, 32, 200)
