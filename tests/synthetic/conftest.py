import pytest

from splatscan.synthetic import generate_scan


@pytest.fixture(scope="session")
def corridor_scan(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth") / "corridor"
    summary = generate_scan(root, "corridor", "tiny", seed=3, noise="paper")
    return root, summary


@pytest.fixture(scope="session")
def office_scan(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth") / "office"
    summary = generate_scan(root, "office", "tiny", seed=1, noise="paper")
    return root, summary
