"""Map your own robot's bag: a ROS 2 bag of poses and camera images through `semmap map`.

Run from the repository root:  python docs/tutorials/bag.py [WORK_DIR]
Needs the `vision` and `ros` extras:  pip install -e '.[vision,ros]'

A real robot's bag has what this script writes: odometry (nav_msgs/Odometry) and camera
images (sensor_msgs/CompressedImage) with time stamps. The script makes a small one
with the rosbags library, so that it runs anywhere; replace it by your own bag.
"""
import io
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch
import torchvision
from PIL import Image
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

import semmap

work = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="semmap-bag-"))
work.mkdir(parents=True, exist_ok=True)
typestore = get_typestore(Stores.LATEST)
T = typestore.types


def stamp(t: float):
    return T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))


def odometry(t: float, x: float, y: float):
    vector = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                       orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    return T["nav_msgs/msg/Odometry"](
        header=T["std_msgs/msg/Header"](stamp=stamp(t), frame_id="odom"), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=vector, angular=vector), covariance=np.zeros(36)))


def camera_image(t: float, x: float):
    """A 64 x 64 PNG whose colour depends on the room the robot is in (4 m per room)."""
    room = min(int(x // 4.0), 2)
    pixels = np.zeros((64, 64, 3), np.uint8)
    pixels[..., room] = 200
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG")
    return T["sensor_msgs/msg/CompressedImage"](
        header=T["std_msgs/msg/Header"](stamp=stamp(t), frame_id="camera"), format="png",
        data=np.frombuffer(buffer.getvalue(), dtype=np.uint8).copy())


def write_tour(path: Path, y: float) -> Path:
    """A 12 m drive along the three rooms: odometry at 10 Hz, an image every 0.3 s."""
    with Writer(path, version=9) as writer:
        odom = writer.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=typestore)
        camera = writer.add_connection("/camera/image/compressed", "sensor_msgs/msg/CompressedImage",
                                       typestore=typestore)
        for k in range(121):
            t, x = 100.0 + 0.1 * k, 0.1 * k
            writer.write(odom, int(t * 1e9), typestore.serialize_cdr(odometry(t, x, y), "nav_msgs/msg/Odometry"))
            if k % 3 == 0:
                writer.write(camera, int(t * 1e9), typestore.serialize_cdr(
                    camera_image(t, x), "sensor_msgs/msg/CompressedImage"))
    return path


for name in ("floor-1", "floor-2"):
    if (work / name).exists():
        sys.exit(f"{work / name} exists: give an empty work folder")
write_tour(work / "floor-1", y=0.0)
write_tour(work / "floor-2", y=5.0)

# The recognizer. Online, torchvision downloads its pretrained ImageNet weights and no
# --weights is needed. This script must run offline, so it makes a stand-in for a
# trained network: an untrained ShuffleNet whose last layer is set so that in each room
# it "sees" three objects of the COLD list (the nearest room look wins). With your robot,
# leave --weights out (or give a file of trained weights: a state_dict saved by torch.save).
ROOM_OBJECTS = (("stove", "microwave", "toaster"), ("desk", "monitor", "bookcase"),
                ("washbasin", "toilet_seat", "soap_dispenser"))
torch.manual_seed(0)
network = torchvision.models.shufflenet_v2_x0_5(weights=None).eval()
preprocess = torchvision.models.ShuffleNet_V2_X0_5_Weights.DEFAULT.transforms()  # no download
last, network.fc = network.fc, torch.nn.Identity()
with torch.no_grad():
    looks = [torch.from_numpy(np.array(Image.open(io.BytesIO(bytes(camera_image(0.0, 4.0 * r + 1).data)))))
             for r in range(3)]
    features = network(torch.stack([preprocess(im.permute(2, 0, 1)) for im in looks]))
    scale = 10.0 / float(torch.cdist(features, features).max()) ** 2
    last.weight.zero_()
    last.bias.fill_(-50.0)
    for room, objects in enumerate(ROOM_OBJECTS):
        for name in objects:  # logit -scale * ||f - f_room||^2, up to a term shared by all classes
            last.weight[semmap.COLD_OBJECTS[name]] = 2 * scale * features[room]
            last.bias[semmap.COLD_OBJECTS[name]] = -scale * float(features[room] @ features[room])
network.fc = last
weights = work / "shufflenet_rooms.pt"
torch.save(network.state_dict(), weights)


def semmap_cli(*args) -> str:
    """Run the `semmap` command (as `python -m semmap.cli`, which is the same thing)."""
    done = subprocess.run([sys.executable, "-m", "semmap.cli", *map(str, args)],
                          capture_output=True, text=True, check=True)
    return done.stdout


# First floor: a new model. Topics are found on their own when there is one of each kind
# (--pose-topic / --image-topic choose otherwise); each image gets the pose
# interpolated at its time stamp.
model = work / "robot.semmap"
print(semmap_cli("map", "--bag", work / "floor-1", "--recognizer", "shufflenet_v2_x0_5", "--weights", weights,
                 "--model", model, "--environment", "floor-1", "--out", work / "out-1"))

# Second floor: --model continues the saved model in a new environment; the place
# categories learned on the first floor carry over.
print(semmap_cli("map", "--bag", work / "floor-2", "--recognizer", "shufflenet_v2_x0_5", "--weights", weights,
                 "--model", model, "--environment", "floor-2", "--out", work / "out-2"))

# The saved model, from Python.
mapper = semmap.SemanticMapper.load(model)
for environment, topological_map in mapper.maps_.items():
    print(f"{environment}: {topological_map.n_nodes} nodes, {topological_map.n_edges} edges, "
          f"categories {mapper.categories(environment).tolist()}")
print("figure of the second floor:", work / "out-2" / "semantic_map.png")
