"""Repository-wide pytest options (tests/conftest.py holds the test fixtures)."""


def pytest_addoption(parser):
    parser.addoption(
        "--update-goldens",
        action="store_true",
        default=False,
        help="rewrite tests/golden/*.npz from the current code and print what changed",
    )


def pytest_report_header(config):
    """The resolved dependency versions (shown without -q; .ci/run prints them as well)."""
    from importlib.metadata import PackageNotFoundError, version

    names = ["numpy", "scipy", "networkx", "PyYAML", "Pint", "rerun-sdk", "matplotlib"]
    found = []
    for name in names:
        try:
            found.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            found.append(f"{name} (not installed)")
    return "blockflow dependencies: " + ", ".join(found)
