"""``python -m hdsumo``: the ``hdsumo`` command."""

from hdsumo.cli import app

if __name__ == "__main__":
    app(prog_name="hdsumo")
