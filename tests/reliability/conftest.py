"""pytest set-up of the reliability tests: importing relsupport puts
tests/server on sys.path, so the test modules can import jlserver."""

import relsupport  # noqa: F401
