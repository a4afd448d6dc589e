// The KR210 scene shared by the replay page (main.js) and the pendant (pendant/pendant.js): the
// arm built from the robot config's URDF joint origins and axes, the shelf, the bin, the
// scene's obstacles and the cylinder, and the stage (renderer, lights, floor grid, camera with orbit controls). The geometry
// comes as JSON in the layout of data.md ("robot" and "scene"), from `kr210ctl view` or from
// `kr210ctl serve` (GET /api/v1/model).
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

const ARM_COLOR = 0xf07800;  // KUKA orange: nothing else in the scene uses this hue
const DARK_COLOR = 0x3c4248;
const SHELF_COLOR = 0x8896a6;
const BIN_COLOR = 0x2f8f5a;
const CYLINDER_COLOR = 0x2f6cf0;
// scene.yaml `obstacles:`: a saturated purple (hue about 290 deg) that nothing else uses.
export const OBSTACLE_COLOR = 0xa030d0;

function v3(a) {
  return new THREE.Vector3(a[0], a[1], a[2]);
}

function material(color) {
  return new THREE.MeshLambertMaterial({ color });
}

/** A cylinder of `radius` from point a to point b (THREE cylinders run along their y axis). */
function rod(a, b, radius, mat) {
  const dir = new THREE.Vector3().subVectors(b, a);
  const length = dir.length();
  const mesh = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, Math.max(length, 1e-3), 24), mat);
  mesh.position.copy(a).addScaledVector(dir, 0.5);
  if (length > 1e-9) {
    mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), dir.clone().normalize());
  }
  return mesh;
}

/** A short cylinder along `axis` at the joint: the motor housing. */
function housing(axis, radius, length, mat) {
  const mesh = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, length, 24), mat);
  mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), v3(axis).normalize());
  return mesh;
}

function box(size, center, mat) {
  const mesh = new THREE.Mesh(new THREE.BoxGeometry(size[0], size[1], size[2]), mat);
  mesh.position.set(center[0], center[1], center[2]);
  return mesh;
}

/**
 * The arm as a chain of groups: joint i's group sits at its URDF origin in its parent link and
 * holds a child group rotated by q_i about the joint axis; link i's shapes hang from that child.
 * The scene graph is therefore the forward kinematics of the URDF.
 */
export function buildRobot(robot) {
  const armMat = material(ARM_COLOR);
  const darkMat = material(DARK_COLOR);
  const root = new THREE.Group();
  root.name = 'robot';
  // Link radii for drawing only, tapering from the base to the wrist.
  const radii = [0.26, 0.2, 0.16, 0.11, 0.08, 0.06];
  // base_link: a pedestal from the floor to joint_1.
  const j1 = robot.joints[0].origin;
  root.add(rod(new THREE.Vector3(0, 0, 0), v3(j1), 0.32, armMat));
  const rotors = [];
  let parent = root;
  for (let i = 0; i < robot.joints.length; ++i) {
    const joint = robot.joints[i];
    const frame = new THREE.Group();
    frame.position.copy(v3(joint.origin));
    parent.add(frame);
    const rotor = new THREE.Group();
    rotor.name = joint.name;
    frame.add(rotor);
    rotors.push({ rotor, axis: v3(joint.axis).normalize() });
    rotor.add(housing(joint.axis, radii[i] * 1.15, radii[i] * 1.6, darkMat));
    const next = i + 1 < robot.joints.length ? robot.joints[i + 1].origin : robot.gripper_joint.origin;
    // Link i drawn as a bent rod: along the link's z first, then along its x, which matches the
    // KR210's links (link_1 rises then reaches forward, link_3 drops a little then reaches out).
    const end = v3(next);
    const corner = new THREE.Vector3(0, 0, end.z);
    if (corner.length() > 1e-6 && corner.distanceTo(end) > 1e-6) {
      rotor.add(rod(new THREE.Vector3(), corner, radii[i], armMat));
      rotor.add(rod(corner, end, radii[i], armMat));
    } else {
      rotor.add(rod(new THREE.Vector3(), end, radii[i], armMat));
    }
    parent = rotor;
  }
  // gripper_link: the gripper base and the two fingers (dark grey, not part of the orange count).
  const gripper = new THREE.Group();
  gripper.name = 'gripper_link';
  gripper.position.copy(v3(robot.gripper_joint.origin));
  parent.add(gripper);
  const g = robot.gripper;
  gripper.add(box(g.base_box, [0, 0, 0], darkMat));
  const fingerMat = material(0x9aa0a6);
  const right = box(g.finger_box, g.right_finger_origin, fingerMat);
  const left = box(g.finger_box, g.left_finger_origin, fingerMat);
  gripper.add(right, left);
  return { root, rotors, gripper, right, left };
}

export function buildScene(sceneData) {
  const group = new THREE.Group();
  const shelfMat = material(SHELF_COLOR);
  for (const b of sceneData.shelf.boxes) group.add(box(b.size, b.center, shelfMat));
  const bin = sceneData.bin;
  const binGroup = new THREE.Group();
  binGroup.position.set(bin.center[0], bin.center[1], bin.center[2]);
  // See-through walls: a cylinder lying in the 1 m deep bin is visible from any camera.
  const binMat = new THREE.MeshLambertMaterial({ color: BIN_COLOR, side: THREE.DoubleSide,
    transparent: true, opacity: 0.28, depthWrite: false });
  const wallHeight = bin.height;
  const wall = new THREE.Mesh(
    new THREE.CylinderGeometry(bin.outer_radius, bin.outer_radius, wallHeight, 48, 1, true), binMat);
  wall.rotation.x = Math.PI / 2;
  wall.position.z = bin.z_min + wallHeight / 2;
  const inner = new THREE.Mesh(
    new THREE.CylinderGeometry(bin.inner_radius, bin.inner_radius, wallHeight, 48, 1, true),
    new THREE.MeshLambertMaterial({ color: 0x1f6a40, side: THREE.DoubleSide, transparent: true,
      opacity: 0.28, depthWrite: false }));
  inner.rotation.x = Math.PI / 2;
  inner.position.z = wall.position.z;
  const floor = new THREE.Mesh(new THREE.CylinderGeometry(bin.inner_radius, bin.inner_radius, bin.floor, 48),
    material(BIN_COLOR));
  floor.rotation.x = Math.PI / 2;
  floor.position.z = bin.z_min + bin.floor / 2;
  binGroup.add(wall, inner, floor);
  group.add(binGroup);
  // Every obstacle of the scene (boxes and cylinders, axis = local z), named obstacle.<name> as
  // the collision model names them.
  const obstacleMat = material(OBSTACLE_COLOR);
  for (const o of sceneData.obstacles || []) {
    let mesh;
    if (o.shape === 'cylinder') {
      const geom = new THREE.CylinderGeometry(o.radius, o.radius, o.length, 32);
      geom.rotateX(Math.PI / 2);
      mesh = new THREE.Mesh(geom, obstacleMat);
    } else {
      mesh = new THREE.Mesh(new THREE.BoxGeometry(o.size[0], o.size[1], o.size[2]), obstacleMat);
    }
    mesh.position.set(o.center[0], o.center[1], o.center[2]);
    if (o.quat_xyzw) mesh.quaternion.set(o.quat_xyzw[0], o.quat_xyzw[1], o.quat_xyzw[2], o.quat_xyzw[3]);
    mesh.name = `obstacle.${o.name}`;
    group.add(mesh);
  }
  const c = sceneData.cylinder;
  const cylGeom = new THREE.CylinderGeometry(c.radius, c.radius, c.length, 32);
  cylGeom.rotateX(Math.PI / 2);  // the target's axis is its local z
  const cylinder = new THREE.Mesh(cylGeom, material(CYLINDER_COLOR));
  cylinder.name = 'cylinder';
  group.add(cylinder);
  return { group, cylinder };
}

/**
 * Renderer, lights, the floor grid and the camera (z up) with orbit controls, in `container`.
 * viewName 'top' looks from above; else from the front, above the shelf and the bin.
 * options.antialias (default true) and options.maxPixelRatio (default: the device's) trade looks
 * for the time a frame takes.
 */
export function createStage(container, viewName, options = {}) {
  const renderer = new THREE.WebGLRenderer({ antialias: options.antialias ?? true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, options.maxPixelRatio ?? Infinity));
  renderer.setClearColor(0x1c2024);
  container.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(3, -4, 6);
  scene.add(sun);
  const grid = new THREE.GridHelper(8, 16, 0x556068, 0x394046);
  grid.rotation.x = Math.PI / 2;  // the grid lies in the floor plane z = 0
  scene.add(grid);
  scene.add(new THREE.AxesHelper(0.5));

  const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 100);
  camera.up.set(0, 0, 1);  // base_link is z-up
  const target = new THREE.Vector3(1.2, 0.7, 1.1);
  if (viewName === 'top') target.set(1.2, 0.7, 0.0);
  if (viewName === 'top') camera.position.set(1.2, 0.6, 9.0);
  else camera.position.set(-2.2, -3.9, 3.3);  // near enough that the cylinder in the bin shows
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.copy(target);
  controls.update();

  function resize() {
    const w = Math.max(1, container.clientWidth);
    const h = Math.max(1, container.clientHeight);
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  /** Page position [x, y] in CSS pixels where a world point [m] is drawn. */
  function project(p) {
    const v = new THREE.Vector3(p[0], p[1], p[2]).project(camera);
    const r = renderer.domElement.getBoundingClientRect();
    return [r.left + ((v.x + 1) / 2) * r.width, r.top + ((1 - v.y) / 2) * r.height];
  }
  return { renderer, scene, camera, controls, resize, project };
}

/**
 * Poses the drawn arm: joint angles q [rad] (6) and the gripper's inner gap `opening` [m].
 * `robotData` is the "robot" object of the model JSON.
 */
export function poseRobot(robot, robotData, q, opening) {
  for (let k = 0; k < robot.rotors.length; ++k) {
    const { rotor, axis } = robot.rotors[k];
    rotor.quaternion.setFromAxisAngle(axis, q[k]);
  }
  // Finger joint q from the inner gap: gap = gap_at_zero - 2 q; positive q closes.
  const g = robotData.gripper;
  const fq = (g.gap_at_zero - opening) / 2;
  robot.right.position.y = g.right_finger_origin[1] + fq;
  robot.left.position.y = g.left_finger_origin[1] - fq;
}

/**
 * The joint angles [rad] as drawn: each rotor's rotation about its joint axis, read back from the
 * scene graph (what the tests compare with the state the page was given).
 */
export function drawnJoints(robot) {
  return robot.rotors.map(({ rotor, axis }) => {
    const q = rotor.quaternion;
    const s = axis.x * q.x + axis.y * q.y + axis.z * q.z;  // sin(angle / 2) along the axis
    return 2 * Math.atan2(s, q.w);
  });
}
