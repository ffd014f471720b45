"""Observers watch a run from outside: console progress, Rerun recordings, custom ones."""

from executive.observers.base import Observer, RunInfo, RunResult, TransitionInfo, Visit

__all__ = ["Observer", "RunInfo", "RunResult", "TransitionInfo", "Visit"]
