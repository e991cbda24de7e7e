"""``python -m hdsumo``: the ``hdsumo`` command."""

from hdsumo.cli import program

if __name__ == "__main__":
    program()
