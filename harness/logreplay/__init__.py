"""`hil replay-log`'s library: a recording of real scans replayed through an emulated scanner
into a localize-only navigator (`bench`), the scanner built from the log (`scanner`), the score
against the log's reference (`score`) and one replay from log to files (`run`)."""
