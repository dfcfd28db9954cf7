"""The typer application every command module registers on."""

import typer

app = typer.Typer(
    name="splatscan",
    help="Indoor asset inventories from 360° drone video: ingest, reconstruct, detect, build the 3D "
         "object codebook, evaluate, and serve the results.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    add_completion=False,
)
