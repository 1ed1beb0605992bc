"""One test file per claim module of reproduction.claims, on synthetic inputs with known answers."""
