"""The harness: worlds, ray casting, scenarios, frames, clock, runs, recording and judging."""
