"""Writes the package's type stub, ``__init__.pyi``, from the settings schema.

Run ``python -m aomap._stubgen`` after changing a setting; the test suite checks that the
committed stub is what this writes.
"""

import pathlib

from ._docs import stub_text

STUB = pathlib.Path(__file__).with_name("__init__.pyi")

if __name__ == "__main__":
    STUB.write_text(stub_text())
    print(f"wrote {STUB}")
