"""messages.message_class: the rclpy class of a ROS type name, or why there is none."""

from __future__ import annotations

import pytest
from sensor_msgs.msg import Image
from std_msgs.msg import UInt64

from colcos_bag.messages import message_class


def test_a_type_name_gives_its_rclpy_class():
    assert message_class("sensor_msgs/msg/Image") is Image
    assert message_class("std_msgs/msg/UInt64") is UInt64


def test_a_type_that_is_not_installed_or_not_a_class_or_malformed_is_refused():
    with pytest.raises(ImportError):
        message_class("no_such_msgs/msg/Thing")
    with pytest.raises(AttributeError, match="NoSuchType"):
        message_class("std_msgs/msg/NoSuchType")
    with pytest.raises(AttributeError) as err:
        message_class("std_msgs/msg/__name__")
    assert str(err.value) == "std_msgs.msg.__name__ is not a message class"
    with pytest.raises(ValueError):
        message_class("std_msgs/UInt64")
