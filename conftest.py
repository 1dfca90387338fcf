"""Test set-up shared by every test directory: ROS 2 isolation.

DDS discovery stays on this host, and each test module talks in its own
ROS_DOMAIN_ID. Domain ids are few (1..101) and other ROS users on the host may
be on any of them, so the node tests also put their nodes in a namespace of
their own (src/velkin_nodes/test/conftest.py, tests/test_e2e_nodes.py): that,
not the domain id, is what keeps foreign traffic out.
"""
import itertools
import os
import sys

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)

# Valid domain ids for Fast DDS on Linux are 0..101 (port arithmetic); 0 is the
# default one other ROS users are on. Start at a per-process offset so that two
# concurrent test runs on the same machine are unlikely to share domains.
_DOMAIN_IDS = (1 + (os.getpid() + k) % 101 for k in itertools.count())


@pytest.fixture(scope='module')
def ros_domain_id():
    """A ROS_DOMAIN_ID no other module of this run uses (until 101 modules)."""
    return next(_DOMAIN_IDS)


@pytest.fixture
def ros_context(ros_domain_id):
    """An initialised rclpy.Context of its own, on the module's domain; shut down after the test."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    yield context
    context.try_shutdown()
