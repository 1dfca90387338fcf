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
    complete: bool  # the scan reached the Data End record and passed over no damaged range
    stopped_by: str  # what ended the scan
    gaps: list = field(default_factory=list)  # (offset, offset resumed at, why) per damaged range passed over

    def __str__(self):
        gaps = ""
        if self.gaps:
            offset, resumed, why = self.gaps[0]
            more = f", and {len(self.gaps) - 1} more" if len(self.gaps) > 1 else ""
            gaps = f"; passed over {resumed - offset} damaged bytes at offset {offset} ({why}){more}"
        if self.complete or (self.gaps and self.stopped_by == "Data End record"):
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
