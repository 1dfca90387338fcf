"""What reading a damaged MCAP file lost: Recovery (a file scanned for want of a usable summary) and Skipped
(messages passed over with skip_errors). McapFile (mcap_file_reader) reports them."""

from dataclasses import dataclass


@dataclass
class Recovery:
    """What scanning a file without a usable summary found."""

    file: str
    reason: str  # why the summary was not used
    messages: int  # messages in the readable part
    readable_bytes: int  # the data is readable up to this offset
    file_bytes: int
    complete: bool  # the scan reached the Data End record (nothing lost)
    stopped_by: str  # what ended the scan

    def __str__(self):
        if self.complete:
            return f"{self.file}: {self.reason}; scanned {self.messages} messages"
        return (f"{self.file}: {self.reason}; recovered {self.messages} messages from the first "
                f"{self.readable_bytes} of {self.file_bytes} bytes (stopped: {self.stopped_by})")


@dataclass
class Skipped:
    """Messages passed over with skip_errors: where, why and how many (None: unknown)."""

    file: str
    offset: object
    topic: object
    messages: object
    reason: str
