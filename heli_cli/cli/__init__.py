"""typer commands: parse, call, print. No numerics here."""
