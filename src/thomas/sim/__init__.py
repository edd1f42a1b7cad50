"""thomas.sim: the simulated robot world (MuJoCo; needs the ``sim`` extra to build a world).

``world`` composes the MJCF of ``assets/`` (arm, room) with a second arm, static markers and a
generated doorbell panel (``panel``) and wraps it with named accessors (:class:`World`);
``camera`` renders, projects and tests the line of sight; ``push`` and ``kinematics`` execute
behaviour vectors; ``audio`` is the microphone and buzzer detector; ``babbling`` the
motor-babbling process (schedules, moves) and ``active_babbling`` a babbler that picks its
commands from its own evidence; ``markers`` the colour palette and roles;
``realistic_panel``, ``lookalike``, ``texture`` and ``lighting`` the ``realistic`` panel family
and its parts; ``gallery`` renders a family's panels; ``robot_model`` loads another body (any
MJCF arm with hinge joints) in place of the robot's arm.  The
modules import without MuJoCo; building a :class:`World` needs it.  See ``docs/world.md``.

::

    from thomas.sim import World, EyeCamera, generate_panel
"""

from thomas.sim.audio import AUDIO_RATE_HZ, BuzzerDetector, synthesize_push_audio
from thomas.sim.babbling import Babbler, MinJerkMove, draw_command_times
from thomas.sim.camera import IMAGE_HEIGHT, IMAGE_WIDTH, EyeCamera, RenderContextError
from thomas.sim.markers import Marker, marker_set
from thomas.sim.panel import ButtonSpec, PanelPose, PanelSpec, available_panel_families, generate_panel
from thomas.sim.push import BEHAVIOUR_DIM, PushController, PushTrace
from thomas.sim.robot_model import RobotModel, load_robot_model
from thomas.sim.world import JOINTS, World, build_world_xml

__all__ = [
    "World",
    "build_world_xml",
    "JOINTS",
    "EyeCamera",
    "RenderContextError",
    "IMAGE_WIDTH",
    "IMAGE_HEIGHT",
    "PanelSpec",
    "ButtonSpec",
    "generate_panel",
    "available_panel_families",
    "PanelPose",
    "PushController",
    "PushTrace",
    "BEHAVIOUR_DIM",
    "BuzzerDetector",
    "synthesize_push_audio",
    "AUDIO_RATE_HZ",
    "Babbler",
    "MinJerkMove",
    "draw_command_times",
    "Marker",
    "marker_set",
    "RobotModel",
    "load_robot_model",
]
