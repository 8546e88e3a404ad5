"""Geometry Nodes groups built once per file and shared by every object that shows them."""
import bpy


def new_geometry_group(name, inputs):
    """A group with Geometry in and out and the extra `inputs` [(name, socket type)].

    Returns (group, {input name: interface socket}, group input node, group output node).
    """
    group = bpy.data.node_groups.new(name, "GeometryNodeTree")
    face = group.interface
    face.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    sockets = {n: face.new_socket(n, in_out="INPUT", socket_type=kind) for n, kind in inputs}
    face.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    return group, sockets, group.nodes.new("NodeGroupInput"), group.nodes.new("NodeGroupOutput")
