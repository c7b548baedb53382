"""Messages that carry the results of background work back to the interface thread.

Workers never touch widgets; they post one of these and the handler (on the interface
thread) reads the fresh results from the session's caches.
"""

from __future__ import annotations

from dataclasses import dataclass

from textual.message import Message

from dilight_review.scene.project import Project
from dilight_review.session import DoubtfulMatch, MatchChange


@dataclass
class ViewComputed(Message):
    """A key pair's correspondence (and what the preview needs) is in the session's cache.

    Attributes:
        pair_index: the key pair that was computed.
    """

    pair_index: int


@dataclass
class DoubtfulFound(Message):
    """The automatic matches of every pair and layer, lowest confidence first.

    Attributes:
        matches: the matches and where they are.
        project: the project they were ranked for (the order holds until an edit).
    """

    matches: list[DoubtfulMatch]
    project: Project | None = None


@dataclass
class MatchesChanged(Message):
    """A settings edit was made and its effect on the matches counted.

    Attributes:
        description: the edit, for people.
        changes: matches that appeared or went, per touched key pair.
    """

    description: str
    changes: list[MatchChange]


@dataclass
class MatchesAccepted(Message):
    """The confident automatic matches of the shot were marked reviewed.

    Attributes:
        confidence: the lowest confidence accepted.
        count: how many matches were marked (0: none was left to mark).
    """

    confidence: float
    count: int


@dataclass
class WorkFailed(Message):
    """A background computation raised.

    Attributes:
        task: what was being done, for people ("matching", "export").
        problem: the one-line error.
    """

    task: str
    problem: str


@dataclass
class ProjectWriteRequested(Message):
    """An edit was made: the project file is to be written (in a worker)."""


@dataclass
class ProjectNotSaved(Message):
    """The project file could not be written; the unsaved edits were taken back.

    Attributes:
        problem: the one-line error.
    """

    problem: str


@dataclass
class ExportProgressed(Message):
    """An export wrote another frame.

    Attributes:
        done: frames handled so far.
        total: frames to handle.
    """

    done: int
    total: int

    def can_replace(self, message: Message) -> bool:
        """A newer progress report makes an older queued one pointless."""
        return isinstance(message, ExportProgressed)


@dataclass
class ExportFinished(Message):
    """An export ended.

    Attributes:
        summary: one line for people ("wrote 23 frames to renders/").
        failed: true when some frames could not be written.
    """

    summary: str
    failed: bool = False


@dataclass
class PivotNudged(Message):
    """The user moved the pivot with the arrow keys on the preview.

    Attributes:
        dx: steps right (negative: left).
        dy: steps down (negative: up).
        large: whether the large step was asked for (shift).
    """

    dx: int
    dy: int
    large: bool = False
