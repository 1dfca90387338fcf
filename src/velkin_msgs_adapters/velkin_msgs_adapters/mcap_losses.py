"""What reading a damaged MCAP file lost: Recovery (a file scanned for want of a usable summary)
and Skipped (messages passed over with skip_errors)."""

from dataclasses import dataclass, field


@dataclass
class Recovery:
    """What scanning a file without a usable summary found."""

    file: str
    reason: str  # why the summary was not used
    messages: int  # messages in the readable part
    readable_bytes: int  # the data is readable up to this offset
    file_bytes: int
    complete: bool  # the scan reached the Data End record (nothing lost at the end; see gaps)
    stopped_by: str  # what ended the scan
    gaps: list = field(default_factory=list)  # (offset, offset resumed at, why) per damaged range passed over

    @property
    def lost_bytes(self):
        """Bytes that could not be read: the damaged ranges passed over, and all after the readable
        part of a file whose scan did not reach its Data End record."""
        tail = 0 if self.complete else self.file_bytes - self.readable_bytes
        return tail + sum(resumed - offset for offset, resumed, _ in self.gaps)

    def __str__(self):
        gaps = ""
        if self.gaps:
            offset, resumed, why = self.gaps[0]
            more = f", and {len(self.gaps) - 1} more" if len(self.gaps) > 1 else ""
            gaps = f"; passed over {resumed - offset} damaged bytes at offset {offset} ({why}){more}"
        if self.complete:
            return f"{self.file}: {self.reason}; scanned {self.messages} messages{gaps}"
        return (f"{self.file}: {self.reason}; recovered {self.messages} messages from the first "
                f"{self.readable_bytes} of {self.file_bytes} bytes{gaps} (stopped: {self.stopped_by})")


@dataclass
class Skipped:
    """Messages passed over with skip_errors: where, why and how many (None: unknown)."""

    file: str
    offset: object
    topic: object
    messages: object
    reason: str
