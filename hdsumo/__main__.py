from hdsumo.cli import app

app(prog_name="hdsumo")
