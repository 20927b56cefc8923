"""The `hil` subcommands, one module each: `add_parser` puts its arguments beside it, `main`
runs it and returns the exit status. Nothing in the library below imports from here."""
