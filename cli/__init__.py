"""Command-line interface: thin typer verbs that call one library function each."""
