"""
Publishes the shoulder's URDF on `robot_description`, as robot_state_publisher does.

A std_msgs/String, transient local.
"""

import sys

from pma_description.model import ShoulderModel
from pma_description.param_schema import load_schema
from pma_description.params import ParameterError
from rclpy.node import Node
from std_msgs.msg import String

from .ros_common import declare_parameters, main_for
from .topics import publisher_qos, ROBOT_DESCRIPTION

SCHEMA = load_schema('pma_ros', 'description_publisher')


class DescriptionPublisher(Node):
    def __init__(self, **kwargs):
        super().__init__('description_publisher', **kwargs)
        declare_parameters(self, SCHEMA)
        path = self.get_parameter('params_file').value or None
        self.model = ShoulderModel.load(path)
        self.pub = self.create_publisher(String, ROBOT_DESCRIPTION,
                                         publisher_qos(ROBOT_DESCRIPTION))
        self.pub.publish(String(data=self.model.urdf))
        self.get_logger().info(f'published robot_description from {self.model.params.source}')


def main(args=None):
    try:
        return main_for(DescriptionPublisher, args)
    except (ParameterError, KeyError, OSError) as exc:
        # a bad shoulder or defaults file: one clear line, not a traceback
        print(f'description_publisher: cannot start: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    raise SystemExit(main())
