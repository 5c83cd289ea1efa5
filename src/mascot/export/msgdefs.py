"""ROS 2 message definitions of the exported topics (the ``ros2msg`` schema text of MCAP).

Each entry is the concatenated definition rosbag2 stores in an MCAP schema: the message,
then every type it uses after a line of 80 ``=`` and ``MSG: package/Type``. The fields are
those of the standard ROS 2 interfaces (Humble and later: ``std_msgs``, ``geometry_msgs``,
``nav_msgs``, ``visualization_msgs``, ``sensor_msgs``); comments and default values are
left out. ``builtin_interfaces/Time`` and ``Duration`` are known to every reader.
"""

from __future__ import annotations

__all__ = ["MSGDEFS", "definition"]

_SEP = "=" * 80

_PARTS = {
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "std_msgs/ColorRGBA": "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
    "std_msgs/String": "string data\n",
    "std_msgs/Float64": "float64 data\n",
    "std_msgs/Bool": "bool data\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
    "nav_msgs/Path": "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
    "sensor_msgs/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data\n",
    "visualization_msgs/UVCoordinate": "float32 u\nfloat32 v\n",
    "visualization_msgs/Marker": (
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\n"
        "int32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\n"
        "int32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\n"
        "int32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n"
        "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n"
        "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n"
        "builtin_interfaces/Duration lifetime\nbool frame_locked\n"
        "geometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\n"
        "string texture_resource\nsensor_msgs/CompressedImage texture\n"
        "visualization_msgs/UVCoordinate[] uv_coordinates\nstring text\n"
        "string mesh_resource\nvisualization_msgs/MeshFile mesh_file\n"
        "bool mesh_use_embedded_materials\n"
    ),
    "visualization_msgs/MeshFile": "string filename\nuint8[] data\n",
    "visualization_msgs/MarkerArray": "visualization_msgs/Marker[] markers\n",
}

_DEPENDS = {
    "std_msgs/Header": (),
    "std_msgs/ColorRGBA": (),
    "std_msgs/String": (),
    "std_msgs/Float64": (),
    "std_msgs/Bool": (),
    "geometry_msgs/Point": (),
    "geometry_msgs/Vector3": (),
    "geometry_msgs/Quaternion": (),
    "geometry_msgs/Pose": ("geometry_msgs/Point", "geometry_msgs/Quaternion"),
    "geometry_msgs/PoseStamped": ("std_msgs/Header", "geometry_msgs/Pose"),
    "nav_msgs/Path": ("std_msgs/Header", "geometry_msgs/PoseStamped"),
    "sensor_msgs/CompressedImage": ("std_msgs/Header",),
    "visualization_msgs/UVCoordinate": (),
    "visualization_msgs/Marker": (
        "std_msgs/Header",
        "geometry_msgs/Pose",
        "geometry_msgs/Vector3",
        "std_msgs/ColorRGBA",
        "geometry_msgs/Point",
        "sensor_msgs/CompressedImage",
        "visualization_msgs/UVCoordinate",
        "visualization_msgs/MeshFile",
    ),
    "visualization_msgs/MeshFile": (),
    "visualization_msgs/MarkerArray": ("visualization_msgs/Marker",),
}


def _closure(name: str) -> list[str]:
    """Every type ``name`` uses, depth first, each once, ``name`` itself excluded."""
    out: list[str] = []

    def visit(n: str) -> None:
        for d in _DEPENDS[n]:
            if d not in out:
                out.append(d)
                visit(d)

    visit(name)
    return out


def definition(datatype: str) -> str:
    """The concatenated ``ros2msg`` definition of ``datatype``.

    Parameters
    ----------
    datatype
        A ROS 2 type name such as ``geometry_msgs/msg/PoseStamped``.

    Returns
    -------
    str
        The definition followed by those of the types it uses.
    """
    short = datatype.replace("/msg/", "/")
    text = _PARTS[short]
    for dep in _closure(short):
        text += f"{_SEP}\nMSG: {dep}\n{_PARTS[dep]}"
    return text


MSGDEFS = {
    f"{k.split('/')[0]}/msg/{k.split('/')[1]}": definition(k)
    for k in (
        "geometry_msgs/PoseStamped",
        "nav_msgs/Path",
        "visualization_msgs/MarkerArray",
        "std_msgs/Float64",
        "std_msgs/Bool",
        "std_msgs/String",
    )
}
"""``datatype -> definition`` of every type :mod:`mascot.export.mcap_bag` writes."""
