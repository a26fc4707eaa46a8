""".kyx text to the immutable IR: lexer, parser, printer, elaboration, walkers."""
