"""Command subscriptions where the newest command wins: a backlog is skipped, not worked through in arrival order.

rclpy hands a subscription's messages to Python one by one, oldest first (``EventsExecutor``: one take, one
deserialisation, one callback each). A command stream faster than the node can take them fills the queue, and from
then on every command acted on is a queue's length old. ``NewestCommand`` subscribes raw (CDR bytes, no rclpy
deserialisation) and, on each message the executor delivers, first takes whatever else is waiting on all its
topics (raw takes, no Python message objects) and hands only the newest to its handler, decoded by the adapters'
CDR decoder (``velkin_msgs_adapters.cdr_decode``). The executor's own later events for the taken messages find
nothing and cost no Python.

Order: on one topic DDS delivers in publication order and the newest is the last taken. Across topics the waiting
messages are ordered by their DDS receipt stamps; the one the executor delivered was received before everything
still waiting (its event was queued first), except after a skipped backlog, when a message may arrive through the
event of an older one: then it is taken as older than what waits on the other topics.

A handler returns True when it accepted the command; a malformed newest (undecodable bytes, or refused by the
handler: it counts its own drop) gives way to the next newest, so a bad message never hides a good one. Skipped
commands are counted in the node's ``counters``: ``commands`` (they were received) and ``coalesced`` (not resolved
on their own), without being decoded.
"""

from velkin_msgs_adapters.cdr_decode import decoder
from velkin_msgs_adapters.cdr_types import CdrError


class NewestCommand:
    """The command topics of ``node`` (a VelkinNode): ``subscribe()`` each, all with KEEP_LAST ``depth``."""

    def __init__(self, node, depth):
        self._node = node
        self._depth = depth
        self._topics = []  # (subscription handle, message class, decode, handler, drop reason)

    def subscribe(self, msg_type, topic, handler, reason):
        """Subscribe ``topic``; ``handler(msg)`` gets the newest command (True: accepted); ``reason``: the drop
        counter of bytes that do not decode."""
        index = len(self._topics)
        callback = self._node.safe(lambda data: self._on_message(index, data), f"{topic} command")
        sub = self._node.create_subscription(msg_type, topic, callback, self._depth, raw=True)
        self._topics.append((sub.handle, msg_type, decoder(msg_type), handler, reason))
        return sub

    def _waiting(self):
        """(receipt stamp, topic index, bytes) of every message waiting on the command topics, taken now."""
        waiting = []
        for index, (handle, msg_type, _, _, _) in enumerate(self._topics):
            # The handles live as long as the node, which is destroyed only after its executor stops: no guard.
            taken = handle.take_message(msg_type, True)
            while taken is not None:
                waiting.append((taken[1]["received_timestamp"], index, taken[0]))
                taken = handle.take_message(msg_type, True)
        return waiting

    def _on_message(self, index, data):
        waiting = self._waiting()
        waiting.sort(key=lambda w: w[0])  # stable: one topic's messages with equal stamps stay in take order
        candidates = [(i, raw) for _, i, raw in reversed(waiting)]
        candidates.append((index, data))  # received before all that still waited
        for k, (i, raw) in enumerate(candidates):
            _, msg_type, decode, handler, reason = self._topics[i]
            try:
                msg = decode(raw)
            except CdrError as e:
                self._node.drop(reason, f"{msg_type.__name__} that does not decode: {e}")
                continue
            if handler(msg):
                older = len(candidates) - 1 - k
                if older:  # superseded before they were resolved: received, never decoded
                    counters = self._node.counters
                    counters["commands"] += older
                    counters["coalesced"] += older
                return
