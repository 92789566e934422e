"""Independent reader and checker of the toolkit's .glb export (numpy only).

Usage: gltf_check.py <motion.glb> <joints.npy> <smplx_neutral_skeleton.json>

Checks the file against the glTF 2.0 rules the Khronos validator enforces for what the file
uses (GLB layout and padding, buffer views and accessor bounds and alignment, min/max that
match the data, animation samplers with increasing times and unit quaternions, a node forest,
skins with matching inverse bind matrices, normalised weights, indices in range), then runs
forward kinematics of the node hierarchy at every key and skins the mesh, and compares both
with the toolkit's joint positions [T, P, 55, 3]. Prints one line per failed rule; exit 1 if any.
"""
import json
import struct
import sys

import numpy as np

COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
TOLERANCE_M = 1e-3
problems = []


def problem(text):
    problems.append(text)


def read_glb(path):
    data = open(path, "rb").read()
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != 0x46546C67 or version != 2:
        problem("GLB header: magic %x version %d" % (magic, version))
    if length != len(data):
        problem("GLB header length %d, file %d bytes" % (length, len(data)))
    chunks, offset = [], 12
    while offset < len(data):
        size, kind = struct.unpack_from("<II", data, offset)
        if size % 4:
            problem("chunk of %d bytes is not 4-byte padded" % size)
        chunks.append((kind, data[offset + 8: offset + 8 + size]))
        offset += 8 + size
    if [k for k, _ in chunks] != [0x4E4F534A, 0x004E4942]:
        problem("chunks are not JSON then BIN: %s" % [hex(k) for k, _ in chunks])
    text = chunks[0][1]
    if text.rstrip(b" ") != text.rstrip():
        problem("JSON chunk padded with something other than spaces")
    return json.loads(text.decode("utf-8")), chunks[1][1]


def accessor_array(doc, binary, index):
    a = doc["accessors"][index]
    view = doc["bufferViews"][a["bufferView"]]
    dtype = np.dtype(COMPONENTS[a["componentType"]])
    width = WIDTH[a["type"]]
    start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    if start % dtype.itemsize:
        problem("accessor %d starts at %d, not a multiple of its component size" % (index, start))
    if "byteStride" in view:
        problem("accessor %d: strided views are not expected here" % index)
    size = a["count"] * width * dtype.itemsize
    if a.get("byteOffset", 0) + size > view["byteLength"]:
        problem("accessor %d overruns its buffer view" % index)
    values = np.frombuffer(binary, dtype=dtype, count=a["count"] * width, offset=start).reshape(a["count"], width)
    for key, reduce in (("min", np.min), ("max", np.max)):
        if key in a:
            if len(a[key]) != width:
                problem("accessor %d: %s has %d values for %d components" % (index, key, len(a[key]), width))
            elif not np.allclose(np.asarray(a[key], dtype=np.float64), reduce(values, axis=0).astype(np.float64), rtol=0, atol=1e-6):
                problem("accessor %d: %s does not match the data" % (index, key))
    return values.astype(np.float64) if dtype == np.float32 else values


def check_layout(doc, binary):
    if doc.get("asset", {}).get("version") != "2.0":
        problem("asset.version is not 2.0")
    if len(doc["buffers"]) != 1 or "uri" in doc["buffers"][0]:
        problem("a GLB keeps its one buffer in the BIN chunk")
    length = doc["buffers"][0]["byteLength"]
    if not (length <= len(binary) < length + 4):
        problem("buffer byteLength %d against BIN chunk %d" % (length, len(binary)))
    for i, v in enumerate(doc["bufferViews"]):
        if v.get("byteOffset", 0) + v["byteLength"] > length:
            problem("buffer view %d overruns the buffer" % i)
        if v.get("target") not in (None, 34962, 34963):
            problem("buffer view %d: target %s" % (i, v.get("target")))


def matrix_of_quaternion(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def check_tree(doc):
    parent = {}
    for i, n in enumerate(doc["nodes"]):
        for c in n.get("children", []):
            if c in parent:
                problem("node %d has two parents" % c)
            parent[c] = i
    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        if root in parent:
            problem("scene node %d is not a root" % root)
    for i in range(len(doc["nodes"])):
        seen, n = set(), i
        while n in parent:
            if n in seen:
                problem("node %d is in a cycle" % i)
                break
            seen.add(n)
            n = parent[n]
    return parent


def animation_keys(doc, binary):
    """{(node, path): values [K, width]} and the key times [K]."""
    anim = doc["animations"][0]
    times, keys = None, {}
    for channel in anim["channels"]:
        sampler = anim["samplers"][channel["sampler"]]
        target = (channel["target"]["node"], channel["target"]["path"])
        if target in keys:
            problem("two channels animate node %d %s" % target)
        a_in = doc["accessors"][sampler["input"]]
        if "min" not in a_in or "max" not in a_in:
            problem("sampler input accessor %d has no min/max" % sampler["input"])
        t = accessor_array(doc, binary, sampler["input"])[:, 0]
        if len(t) > 1 and not np.all(np.diff(t) > 0):
            problem("sampler input times are not strictly increasing")
        times = t if times is None else times
        out = accessor_array(doc, binary, sampler["output"])
        if sampler.get("interpolation", "LINEAR") == "LINEAR" and len(out) != len(t):
            problem("sampler output has %d keys for %d times" % (len(out), len(t)))
        if target[1] == "rotation":
            norms = np.linalg.norm(out, axis=1)
            if np.abs(norms - 1).max() > 5e-4:
                problem("node %d: rotation keys are not unit quaternions" % target[0])
        keys[target] = out
    return times, keys


def world_transforms(doc, parent, keys, k):
    """Per node: (R [3,3], t [3]) of its world transform at key k."""
    local = []
    for i, n in enumerate(doc["nodes"]):
        t = np.asarray(keys[(i, "translation")][k] if (i, "translation") in keys else n.get("translation", [0, 0, 0]), dtype=np.float64)
        q = keys[(i, "rotation")][k] if (i, "rotation") in keys else n.get("rotation", [0, 0, 0, 1])
        local.append((matrix_of_quaternion(np.asarray(q, dtype=np.float64)), t))
    world = {}

    def resolve(i):
        if i not in world:
            R, t = local[i]
            if i in parent:
                Rp, tp = resolve(parent[i])
                world[i] = (Rp @ R, Rp @ t + tp)
            else:
                world[i] = (R, t)
        return world[i]

    for i in range(len(doc["nodes"])):
        resolve(i)
    return world


def main():
    glb_path, joints_path, skeleton_path = sys.argv[1:4]
    doc, binary = read_glb(glb_path)
    check_layout(doc, binary)
    parent = check_tree(doc)
    joints = np.load(joints_path)  # [T, P, 55, 3]
    names = json.load(open(skeleton_path))["joint_names"]
    T, P = joints.shape[0], joints.shape[1]
    times, keys = animation_keys(doc, binary)
    if len(times) != T:
        problem("%d keys for %d frames" % (len(times), T))
    skins = doc.get("skins", [])
    if len(skins) != P:
        problem("%d skins for %d people" % (len(skins), P))
    worst_joint, worst_vertex = 0.0, 0.0
    for p, skin in enumerate(skins):
        joint_nodes = skin["joints"]
        got = [doc["nodes"][j].get("name") for j in joint_nodes]
        want = ["P%d_%s" % (p + 1, n) for n in names]
        if got != want:
            problem("skin %d joints are not the SMPL-X joints in order" % p)
        ibm = accessor_array(doc, binary, skin["inverseBindMatrices"])
        if len(ibm) != len(joint_nodes):
            problem("skin %d: %d inverse bind matrices for %d joints" % (p, len(ibm), len(joint_nodes)))
        ibm = ibm.reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major
        mesh_nodes = [n for n in doc["nodes"] if n.get("skin") == p]
        if len(mesh_nodes) != 1 or "mesh" not in mesh_nodes[0]:
            problem("skin %d is not used by exactly one mesh node" % p)
            continue
        if any(k in mesh_nodes[0] for k in ("translation", "rotation", "scale", "matrix")):
            problem("skinned mesh node %d has a transform of its own" % p)
        primitive = doc["meshes"][mesh_nodes[0]["mesh"]]["primitives"][0]
        attributes = primitive["attributes"]
        if "min" not in doc["accessors"][attributes["POSITION"]]:
            problem("POSITION accessor without min/max")
        for name in ("POSITION", "JOINTS_0", "WEIGHTS_0"):
            if doc["bufferViews"][doc["accessors"][attributes[name]]["bufferView"]].get("target") != 34962:
                problem("%s view is not an ARRAY_BUFFER" % name)
        position = accessor_array(doc, binary, attributes["POSITION"])
        skin_joint = accessor_array(doc, binary, attributes["JOINTS_0"]).astype(np.int64)
        weight = accessor_array(doc, binary, attributes["WEIGHTS_0"])
        index = accessor_array(doc, binary, primitive["indices"])[:, 0].astype(np.int64)
        if doc["accessors"][primitive["indices"]]["componentType"] not in (5121, 5123, 5125) or len(index) % 3:
            problem("indices are not unsigned triangles")
        if index.max() >= len(position):
            problem("an index is past the vertices")
        if skin_joint.max() >= len(joint_nodes):
            problem("JOINTS_0 names a joint the skin does not have")
        if np.abs(weight.sum(axis=1) - 1).max() > 2e-7 * 4:
            problem("WEIGHTS_0 do not sum to 1")
        if primitive.get("material", 0) >= len(doc.get("materials", [])):
            problem("primitive material out of range")
        # Vertices that sit on a rest joint (the bones' tips) must follow that joint.
        rest = np.array([-ibm[j][:3, 3] for j in range(len(joint_nodes))])
        on_joint = [(v, int(np.argmin(np.linalg.norm(rest - position[v], axis=1)))) for v in range(len(position))]
        on_joint = [(v, j) for v, j in on_joint if np.linalg.norm(rest[j] - position[v]) < 1e-6]
        for k in range(min(T, len(times))):
            world = world_transforms(doc, parent, keys, k)
            fk = np.array([world[n][1] for n in joint_nodes])
            worst_joint = max(worst_joint, np.abs(fk - joints[k, p]).max())
            for v, j in on_joint:
                skinned = np.zeros(3)
                for c in range(4):
                    if weight[v, c] == 0:
                        continue
                    R, t = world[joint_nodes[skin_joint[v, c]]]
                    M = np.eye(4)
                    M[:3, :3], M[:3, 3] = R, t
                    skinned += weight[v, c] * (M @ ibm[skin_joint[v, c]] @ np.append(position[v], 1))[:3]
                worst_vertex = max(worst_vertex, np.abs(skinned - joints[k, p, j]).max())
    if worst_joint > TOLERANCE_M:
        problem("node forward kinematics differs from the joints by %.6f m" % worst_joint)
    if worst_vertex > TOLERANCE_M:
        problem("skinned bone tips differ from the joints by %.6f m" % worst_vertex)
    for text in problems:
        print("glTF check: " + text)
    print("glTF check: %d rule(s) broken; joints within %.2e m, skinned tips within %.2e m" % (len(problems), worst_joint, worst_vertex))
    return 1 if problems else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (ValueError, KeyError, IndexError, struct.error) as e:  # a file too broken to read on
        for text in problems:
            print("glTF check: " + text)
        print("glTF check: unreadable: %s" % e)
        sys.exit(1)
