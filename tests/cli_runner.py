"""Running the click CLI in-process for the tests (imported by the CLI test files)."""

from click.testing import CliRunner

from spring_opt.cli.main import cli


def runner() -> CliRunner:
    """A runner that keeps stderr apart from stdout (click ≥ 8.2 always does; 8.1 needs the flag)."""
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:
        return CliRunner()


def run(args):
    return runner().invoke(cli, args, catch_exceptions=False)


def assert_one_error_line(result):
    """Bad input: non-zero exit, nothing on stdout, exactly one 'error: ...' line on stderr."""
    assert result.exit_code != 0
    assert result.stdout == ""
    assert "Traceback" not in result.stderr and "Traceback" not in result.stdout
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
