"""Golden flights: scripted, seeded in-process flights whose frame logs must stay byte-identical.

:mod:`tests.golden.flights` defines the flights; ``digests.json`` holds the SHA-256 of each flight's frame log
(``python -m sitl --log`` format); ``tests/closed_loop/test_golden_flights.py`` flies them and compares.
A behaviour change regenerates the digests in its own commit (``python -m tests.golden.flights --write``),
with the reason in the commit message.
"""
