// iorac replay: builds the scene of the document in #iorac-replay (format of
// crates/iorac-view/src/document.rs) with three.js and replays it.
//
// Scene graph: one node per body, `placement` (fixed, in the parent's joint node) then
// `joint` (userData.kind = 'body': its rotation or translation is the coordinate), so every
// node's world matrix is the forward kinematics of the replayed coordinates. Shapes, frames,
// tips, centres of mass and beliefs hang below the joint node of their body. Every object a
// test may look for carries userData.kind and userData.name.
'use strict';
(async function main() {
  const statusEl = document.getElementById('status');
  // Milliseconds after navigation start at each stage of the start-up.
  const api = (window.ioracReplay = { ready: false, timings: { script: performance.now() } });
  function fail(message) {
    statusEl.textContent = message;
    statusEl.classList.add('error');
    api.error = message;
  }
  let data;
  let THREE;
  let OrbitControls;
  try {
    if (new Uint8Array(new Uint32Array([1]).buffer)[0] !== 1) {
      throw new Error('this replay needs a little-endian computer');
    }
    data = JSON.parse(document.getElementById('iorac-replay').textContent);
    api.timings.parsed = performance.now();
    if (data.format !== 1) throw new Error('replay format ' + data.format + ' is not known to this page');
    const text = (id) => document.getElementById(id).textContent;
    const blobUrl = (src) => URL.createObjectURL(new Blob([src], { type: 'text/javascript' }));
    const coreUrl = blobUrl(text('three-core'));
    const moduleUrl = blobUrl(text('three-module').replaceAll("from './three.core.js'", "from '" + coreUrl + "'"));
    const controlsUrl = blobUrl(text('three-orbit-controls').replace("from 'three'", "from '" + moduleUrl + "'"));
    THREE = await import(moduleUrl);
    OrbitControls = (await import(controlsUrl)).OrbitControls;
    api.timings.three = performance.now();
  } catch (e) {
    fail('cannot start the replay: ' + e.message);
    return;
  }
  try {
    start();
  } catch (e) {
    fail('the replay failed: ' + e.message);
    throw e;
  }

  function decode(buffer) {
    if (!buffer) return null;
    const binary = atob(buffer.base64);
    const bytes = new Uint8Array(binary.length);
    for (let i = 0; i < binary.length; i++) bytes[i] = binary.charCodeAt(i);
    const Type = { f64: Float64Array, f32: Float32Array, u32: Uint32Array }[buffer.dtype];
    return new Type(bytes.buffer, 0, buffer.length);
  }

  function start() {
    const sceneData = data.scene;
    const scale = sceneData.scale;
    const times = decode(data.time.t);
    const frames = data.time.frames;
    const nq = data.coordinates.length;
    const up = new THREE.Vector3().fromArray(sceneData.up);
    const colors = {
      body: 0x8ea4b8, joint: 0x44515e, com: 0x222222, weight: 0x6b4f2a, belief: 0xe4572e,
      truth: 0x2e9e4f, tetra: 0xe4a52e, negative: 0x3465a4, reference: 0x9aa3ad, closure: 0xb0307a,
    };

    // ---------------------------------------------------------------- renderer, camera
    const canvas = document.getElementById('scene');
    const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0xe9edf1);
    const camera = new THREE.PerspectiveCamera(40, 1, scale * 0.01, scale * 200);
    camera.up.copy(up);
    const controls = new OrbitControls(camera, canvas);
    controls.addEventListener('change', requestRender);
    scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    scene.add(sun);
    const grid = new THREE.GridHelper(scale * 6, 12, 0xaab4bf, 0xcfd6dd);
    grid.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), up);
    grid.userData = { kind: 'grid' };
    scene.add(grid);
    const worldAxes = new THREE.AxesHelper(scale * 0.3);
    worldAxes.userData = { kind: 'world-axes' };
    scene.add(worldAxes);

    const material = (color, opts) => new THREE.MeshStandardMaterial(Object.assign({ color, roughness: 0.6, metalness: 0.1 }, opts || {}));
    const meshGeometries = sceneData.meshes.map((m) => {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(decode(m.positions), 3));
      g.setIndex(new THREE.BufferAttribute(decode(m.indices), 1));
      g.computeVertexNormals();
      return g;
    });

    function placeObject(object, placement) {
      object.position.fromArray(placement.position);
      object.quaternion.fromArray(placement.quaternion);
    }

    function shapeMesh(shape, mat) {
      const g = shape.geometry;
      let geometry;
      if (g.kind === 'box') geometry = new THREE.BoxGeometry(g.size[0], g.size[1], g.size[2]);
      else if (g.kind === 'sphere') geometry = new THREE.SphereGeometry(g.radius, 24, 16);
      else if (g.kind === 'cylinder') geometry = new THREE.CylinderGeometry(g.radius, g.radius, g.length, 24).rotateX(Math.PI / 2);
      else if (g.kind === 'capsule') geometry = new THREE.CapsuleGeometry(g.radius, g.length, 6, 16).rotateX(Math.PI / 2);
      else if (g.kind === 'mesh') geometry = meshGeometries[g.mesh];
      else throw new Error('unknown shape kind ' + g.kind);
      const mesh = new THREE.Mesh(geometry, mat);
      placeObject(mesh, shape.origin);
      if (g.kind === 'mesh') mesh.scale.fromArray(g.scale);
      return mesh;
    }

    // ---------------------------------------------------------------- kinematic trees
    // Builds one tree of the plant: returns its root and the joint node of every body.
    function buildTree(kindPrefix, bodyMaterial, full) {
      const root = new THREE.Group();
      root.userData = { kind: kindPrefix + 'root' };
      const joints = [];
      sceneData.bodies.forEach((b, i) => {
        const placement = new THREE.Object3D();
        placeObject(placement, b.placement);
        placement.userData = { kind: kindPrefix + 'placement', name: b.name };
        const joint = new THREE.Group();
        joint.userData = { kind: kindPrefix + 'body', name: b.name, index: i, coordinate: b.joint.coordinate };
        placement.add(joint);
        (b.parent === null ? root : joints[b.parent]).add(placement);
        joints.push(joint);
        if (full && b.joint.axis) {
          const r = b.link_radius;
          const axis = new THREE.Vector3().fromArray(b.joint.axis);
          const geometry = b.joint.kind === 'revolute'
            ? new THREE.CylinderGeometry(r * 1.35, r * 1.35, r * 3.2, 20)
            : new THREE.BoxGeometry(r * 2.2, r * 4, r * 2.2);
          const marker = new THREE.Mesh(geometry, material(colors.joint));
          marker.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), axis);
          marker.userData = { kind: 'joint-marker', name: b.joint.name, layer: 'bodies' };
          joint.add(marker);
        }
      });
      const parentOf = (body) => (body === null ? root : joints[body]);
      sceneData.shapes.forEach((s, i) => {
        const c = s.color ? new THREE.Color().setRGB(s.color[0], s.color[1], s.color[2], THREE.SRGBColorSpace) : colors.body;
        const mat = full ? material(c, s.color && s.color[3] < 1 ? { transparent: true, opacity: s.color[3] } : {}) : bodyMaterial;
        const mesh = shapeMesh(s, mat);
        const name = s.source.from === 'visual' ? s.source.link + '/visual' + s.source.index : (s.body === null ? 'world' : sceneData.bodies[s.body].name) + '/shape' + i;
        mesh.userData = { kind: kindPrefix + 'shape', name, from: s.source.from, link: s.source.link, visual: s.source.index, layer: 'bodies' };
        parentOf(s.body).add(mesh);
        if (full && s.tip) {
          const tip = new THREE.Object3D();
          tip.position.fromArray(s.tip.point);
          tip.userData = { kind: 'tip', name: sceneData.bodies[s.body].name + '>' + s.tip.target, body: sceneData.bodies[s.body].name, target: s.tip.target };
          parentOf(s.body).add(tip);
        }
      });
      return { root, joints, parentOf };
    }

    const plant = buildTree('', null, true);
    plant.root.userData.kind = 'plant';
    scene.add(plant.root);

    // Frames (axes), centres of mass, point weights.
    const frameNodes = sceneData.frames.map((f) => {
      const node = new THREE.Object3D();
      placeObject(node, f.placement);
      node.userData = { kind: 'frame', name: f.name };
      const axes = new THREE.AxesHelper(scale * 0.12);
      axes.userData = { kind: 'frame-axes', layer: 'frames' };
      node.add(axes);
      plant.parentOf(f.body).add(node);
      return node;
    });
    const markerRadius = scale * 0.025;
    sceneData.centres_of_mass.forEach((c) => {
      const s = new THREE.Mesh(new THREE.SphereGeometry(markerRadius, 16, 12), material(colors.com));
      s.position.fromArray(c.point);
      s.userData = { kind: 'com', name: sceneData.bodies[c.body].name, mass: c.mass, layer: 'coms' };
      plant.joints[c.body].add(s);
    });
    sceneData.point_weights.forEach((w) => {
      const s = new THREE.Mesh(new THREE.SphereGeometry(markerRadius * 0.8, 16, 12), material(colors.weight));
      s.userData = { kind: 'point-weight', name: sceneData.frames[w.frame].name, mass: w.mass, layer: 'coms' };
      frameNodes[w.frame].add(s);
    });

    // Closures: a segment between the two frames, redrawn each frame.
    const closureLines = sceneData.closures.filter((c) => c.frames).map((c) => {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(6), 3));
      const line = new THREE.Line(g, new THREE.LineBasicMaterial({ color: colors.closure }));
      line.userData = { kind: 'closure', name: c.name, layer: 'closures' };
      line.frustumCulled = false;
      scene.add(line);
      const ring = new THREE.Mesh(new THREE.TorusGeometry(markerRadius * 1.2, markerRadius * 0.25, 8, 24), material(colors.closure));
      ring.userData = { kind: 'closure-pin', name: c.name, layer: 'closures' };
      frameNodes[c.frames[0]].add(ring);
      return { closure: c, line };
    });

    // The reference, a ghost of the plant at r (when every coordinate is controlled).
    const referenceFrames = decode(data.reference);
    let ghost = null;
    if (referenceFrames) {
      ghost = buildTree('reference-', material(colors.reference, { transparent: true, opacity: 0.28, depthWrite: false }), false);
      ghost.root.userData.layer = 'reference';
      scene.add(ghost.root);
    }

    // ---------------------------------------------------------------- beliefs
    const rowNames = data.belief_row;
    const ROW = rowNames.length;
    const at = (name) => rowNames.indexOf(name);
    const I = { mass: at('mass'), com: at('com_x'), centre: at('centre_x'), quat: at('axes_qx'), semi: at('semi_axis_1'), physical: at('physical'), c: at('c1') };
    const unitSphere = new THREE.SphereGeometry(1, 32, 20);
    const beliefTracks = data.variants.map((v) => v.beliefs.map(decode));
    const blocks = data.blocks.map((b, bi) => {
      const group = new THREE.Group();
      placeObject(group, b.placement);
      group.userData = { kind: 'block', name: b.name };
      plant.parentOf(b.body).add(group);
      const out = { data: b, group, index: bi };
      const truth = b.truth;
      let referenceMass = truth && truth[I.mass] ? Math.abs(truth[I.mass]) : 0;
      beliefTracks.forEach((tracks) => {
        const t = tracks[bi];
        for (let k = 0; k < frames; k++) referenceMass = Math.max(referenceMass, Math.abs(t[k * ROW + I.mass]) || 0);
      });
      out.referenceMass = referenceMass || 1;
      if (b.vertices) {
        const v = b.vertices.map((x) => new THREE.Vector3().fromArray(x));
        const g = new THREE.BufferGeometry().setFromPoints([v[0], v[1], v[2], v[0], v[3], v[1], v[1], v[3], v[2], v[2], v[3], v[0]]);
        g.computeVertexNormals();
        const tetra = new THREE.Mesh(g, material(colors.tetra, { transparent: true, opacity: 0.18, side: THREE.DoubleSide, depthWrite: false }));
        tetra.userData = { kind: 'tetrahedron', name: b.name, vertex_frames: b.vertex_frames, layer: 'tetrahedra' };
        const edges = new THREE.LineSegments(new THREE.EdgesGeometry(g), new THREE.LineBasicMaterial({ color: colors.tetra }));
        edges.userData = { kind: 'tetrahedron-edges', layer: 'tetrahedra' };
        tetra.add(edges);
        group.add(tetra);
        out.vertices = v.map((x, j) => {
          const s = new THREE.Mesh(new THREE.SphereGeometry(1, 16, 12), material(colors.tetra));
          s.position.copy(x);
          s.userData = { kind: 'tetrahedron-vertex', name: b.name + '.c' + (j + 1), layer: 'tetrahedra' };
          group.add(s);
          return s;
        });
      }
      const comRadius = markerRadius * 1.3;
      out.com = new THREE.Mesh(new THREE.SphereGeometry(comRadius, 20, 14), material(colors.belief));
      out.com.userData = { kind: 'belief-com', name: b.name, layer: 'belief' };
      out.ellipsoid = new THREE.Mesh(unitSphere, material(colors.belief, { transparent: true, opacity: 0.16, depthWrite: false }));
      out.ellipsoid.userData = { kind: 'belief-ellipsoid', name: b.name, layer: 'ellipsoids' };
      out.error = new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]), new THREE.LineBasicMaterial({ color: colors.belief }));
      out.error.userData = { kind: 'belief-com-error', name: b.name, layer: 'belief' };
      out.error.frustumCulled = false;
      group.add(out.com, out.ellipsoid, out.error);
      if (truth) {
        const wire = new THREE.MeshBasicMaterial({ color: colors.truth, wireframe: true, transparent: true, opacity: 0.3 });
        if (truth[I.com] !== null) {
          const c = new THREE.Mesh(new THREE.SphereGeometry(comRadius * 1.25, 12, 8), wire);
          c.position.set(truth[I.com], truth[I.com + 1], truth[I.com + 2]);
          c.userData = { kind: 'true-com', name: b.name, layer: 'truth' };
          group.add(c);
          out.trueCom = c;
        }
        if (truth[I.semi] !== null) {
          const e = new THREE.Mesh(new THREE.SphereGeometry(1, 12, 6), wire);
          setEllipsoid(e, truth, 0);
          e.userData = { kind: 'true-ellipsoid', name: b.name, layer: 'ellipsoids' };
          group.add(e);
        }
      }
      return out;
    });

    function setEllipsoid(mesh, row, o) {
      const semi = [row[o + I.semi], row[o + I.semi + 1], row[o + I.semi + 2]];
      if (semi.some((s) => s === null || !Number.isFinite(s))) {
        mesh.visible = false;
        return;
      }
      mesh.position.set(row[o + I.centre], row[o + I.centre + 1], row[o + I.centre + 2]);
      mesh.quaternion.set(row[o + I.quat], row[o + I.quat + 1], row[o + I.quat + 2], row[o + I.quat + 3]).normalize();
      // Drawn no larger than 3 scene scales (an adapting estimate can be far off); the
      // belief table gives the numbers.
      const cap = 3 * scale;
      mesh.scale.set(Math.min(Math.max(semi[0], 1e-4), cap), Math.min(Math.max(semi[1], 1e-4), cap), Math.min(Math.max(semi[2], 1e-4), cap));
    }

    // ---------------------------------------------------------------- state and time
    const variants = data.variants.map((v) => ({ name: v.name, q: decode(v.q), errors: v.errors, torques: v.torques, ended: v.ended_early }));
    const state = { t: times[0], frame: 0, playing: false, speed: 1, variant: 0, joint: 0, motor: data.joint_motor[0] ?? -1, lastWall: 0 };
    const layers = { bodies: true, frames: false, coms: true, tetrahedra: true, belief: true, truth: true, ellipsoids: true, reference: !!ghost, closures: true, grid: true };
    const layerNames = { bodies: 'bodies', frames: 'frames', coms: 'centres of mass', tetrahedra: 'tetrahedrons', belief: 'estimated COM', truth: 'true COM', ellipsoids: 'inertia ellipsoids', reference: 'reference r', closures: 'closures', grid: 'grid' };
    const q = new Float64Array(nq);
    const axisOf = sceneData.bodies.map((b) => (b.joint.axis ? new THREE.Vector3().fromArray(b.joint.axis) : null));

    function frameAt(t) {
      let lo = 0;
      let hi = frames - 1;
      if (t <= times[0]) return 0;
      if (t >= times[hi]) return hi;
      while (hi - lo > 1) {
        const mid = (lo + hi) >> 1;
        if (times[mid] <= t) lo = mid;
        else hi = mid;
      }
      return lo;
    }

    // Coordinates of variant v at time t: the frame's values, linear between frames; the
    // last finite frame once a run has ended early.
    function coordinatesAt(source, t, out) {
      let k = frameAt(t);
      const w = k < frames - 1 ? (t - times[k]) / (times[k + 1] - times[k]) : 0;
      let finite = true;
      for (let i = 0; i < nq; i++) {
        const a = source[k * nq + i];
        out[i] = w === 0 ? a : a + w * (source[(k + 1) * nq + i] - a);
        if (!Number.isFinite(out[i])) finite = false;
      }
      if (finite) return true;
      while (k > 0) {
        k--;
        let ok = true;
        for (let i = 0; i < nq; i++) if (!Number.isFinite(source[k * nq + i])) ok = false;
        if (ok) {
          for (let i = 0; i < nq; i++) out[i] = source[k * nq + i];
          return false;
        }
      }
      return false;
    }

    function pose(tree, coordinates) {
      sceneData.bodies.forEach((b, i) => {
        const c = b.joint.coordinate;
        if (c === null) return;
        const node = tree.joints[i];
        if (b.joint.kind === 'revolute') node.quaternion.setFromAxisAngle(axisOf[i], coordinates[c]);
        else node.position.copy(axisOf[i]).multiplyScalar(coordinates[c]);
      });
    }

    const refQ = new Float64Array(nq);
    const tmpA = new THREE.Vector3();
    const tmpB = new THREE.Vector3();
    function update() {
      const v = variants[state.variant];
      const moving = coordinatesAt(v.q, state.t, q);
      pose(plant, q);
      if (ghost) {
        coordinatesAt(referenceFrames, state.t, refQ);
        pose(ghost, refQ);
      }
      const k = frameAt(state.t);
      const kb = k < frames - 1 && state.t - times[k] > times[k + 1] - state.t ? k + 1 : k;
      state.frame = kb;
      blocks.forEach((b) => {
        const row = beliefTracks[state.variant][b.index];
        const o = kb * ROW;
        const m = row[o + I.mass];
        const com = [row[o + I.com], row[o + I.com + 1], row[o + I.com + 2]];
        const comOk = com.every(Number.isFinite);
        b.com.visible = comOk && layers.belief;
        if (comOk) {
          b.com.position.fromArray(com);
          b.com.scale.setScalar(Math.max(0.25, Math.cbrt(Math.abs(m) / b.referenceMass)));
        }
        setEllipsoid(b.ellipsoid, row, o);
        if (layers.ellipsoids && Number.isFinite(row[o + I.semi])) b.ellipsoid.visible = true;
        const physical = row[o + I.physical] === 1;
        b.ellipsoid.material.color.setHex(physical ? colors.belief : 0x7a1a88);
        b.ellipsoid.material.opacity = physical ? 0.16 : 0.07;
        if (b.trueCom && comOk) {
          const p = b.error.geometry.attributes.position;
          p.setXYZ(0, com[0], com[1], com[2]);
          p.setXYZ(1, b.trueCom.position.x, b.trueCom.position.y, b.trueCom.position.z);
          p.needsUpdate = true;
          b.error.visible = layers.belief;
        } else b.error.visible = false;
        if (b.vertices) {
          b.vertices.forEach((s, j) => {
            const c = row[o + I.c + j];
            const size = markerRadius * 0.5 + markerRadius * 1.2 * Math.sqrt(Math.abs(c) / b.referenceMass);
            s.scale.setScalar(Number.isFinite(size) ? size : markerRadius * 0.5);
            s.material.color.setHex(c < 0 ? colors.negative : colors.tetra);
          });
        }
      });
      scene.updateMatrixWorld(true);
      closureLines.forEach(({ closure, line }) => {
        frameNodes[closure.frames[0]].getWorldPosition(tmpA);
        frameNodes[closure.frames[1]].getWorldPosition(tmpB);
        const p = line.geometry.attributes.position;
        p.setXYZ(0, tmpA.x, tmpA.y, tmpA.z);
        p.setXYZ(1, tmpB.x, tmpB.y, tmpB.z);
        p.needsUpdate = true;
        closure.gap = tmpA.distanceTo(tmpB);
      });
      slider.value = String(state.t);
      clock.textContent = state.t.toFixed(3) + ' s';
      const ended = v.ended && !moving;
      statusEl.classList.toggle('error', !!ended);
      statusEl.textContent = ended ? 'run ' + v.name + ' ended early at ' + (v.ended.t_s === null ? 'its last sample' : v.ended.t_s + ' s') + ': ' + v.ended.message : data.scenario.name + ' · ' + v.name + ' · frame ' + (kb + 1) + ' of ' + frames;
      updateBeliefTable();
      updateClosureTable();
      requestRender();
    }

    function seek(t) {
      const x = Number(t);
      if (!Number.isFinite(x)) return;
      state.t = Math.min(Math.max(x, times[0]), times[frames - 1]);
      update();
    }

    // ---------------------------------------------------------------- panel
    const $ = (id) => document.getElementById(id);
    const slider = $('time');
    const clock = $('clock');
    $('title').textContent = data.scenario.name;
    $('description').textContent = (data.scenario.description || '') + ' (' + data.scenario.file + ', seed ' + data.scenario.seed + ')';
    slider.min = String(times[0]);
    slider.max = String(times[frames - 1]);
    slider.addEventListener('input', () => {
      pause();
      seek(parseFloat(slider.value));
    });
    const variantSelect = $('variant');
    variants.forEach((v, i) => variantSelect.add(new Option(v.name, String(i))));
    variantSelect.addEventListener('change', () => {
      state.variant = Number(variantSelect.value);
      drawMarkers();
      plotCache = null;
      update();
    });
    const jointSelect = $('joint');
    data.controlled.forEach((c, i) => jointSelect.add(new Option(data.coordinates[c], String(i))));
    const motorSelect = $('motor');
    motorSelect.add(new Option('none', '-1'));
    data.motors.forEach((m, i) => motorSelect.add(new Option(m, String(i))));
    motorSelect.value = String(state.motor);
    jointSelect.addEventListener('change', () => {
      state.joint = Number(jointSelect.value);
      state.motor = data.joint_motor[state.joint] ?? -1;
      motorSelect.value = String(state.motor);
      plotCache = null;
      requestRender();
    });
    motorSelect.addEventListener('change', () => {
      state.motor = Number(motorSelect.value);
      plotCache = null;
      requestRender();
    });
    const layerBox = $('layers');
    Object.keys(layers).forEach((key) => {
      if (key === 'reference' && !ghost) return;
      const label = document.createElement('label');
      const box = document.createElement('input');
      box.type = 'checkbox';
      box.checked = layers[key];
      box.dataset.layer = key;
      box.addEventListener('change', () => {
        layers[key] = box.checked;
        applyLayers();
        update();
      });
      label.append(box, ' ' + layerNames[key]);
      layerBox.append(label);
    });
    function applyLayers() {
      scene.traverse((o) => {
        const layer = o.userData.layer;
        if (layer) o.visible = layers[layer];
      });
      grid.visible = layers.grid;
      worldAxes.visible = layers.frames;
      if (ghost) ghost.root.visible = layers.reference;
    }

    const fmt = (x, digits) => (x === null || x === undefined || !Number.isFinite(x) ? '–' : Number(x).toFixed(digits === undefined ? 3 : digits));
    function updateBeliefTable() {
      const box = $('belief-table');
      if (!blocks.length) {
        box.textContent = 'no uncertain body';
        return;
      }
      let html = '';
      blocks.forEach((b) => {
        const row = beliefTracks[state.variant][b.index];
        const o = state.frame * ROW;
        const e = (n) => row[o + n];
        const t = b.data.truth;
        const tv = (n) => (t ? t[n] : null);
        const comErr = t && t[I.com] !== null ? Math.hypot(e(I.com) - t[I.com], e(I.com + 1) - t[I.com + 1], e(I.com + 2) - t[I.com + 2]) : null;
        const physical = e(I.physical) === 1;
        html += '<table><caption>' + escapeHtml(b.data.name) + ' <small>(' + b.data.kind.replace(/_/g, ' ') + ')</small></caption>';
        html += '<tr><th></th><th><span class="swatch" style="background:#e4572e"></span>estimate</th><th><span class="swatch" style="background:#2e9e4f"></span>true</th></tr>';
        html += '<tr><td>mass (kg)</td><td>' + fmt(e(I.mass)) + '</td><td>' + fmt(tv(I.mass)) + '</td></tr>';
        ['x', 'y', 'z'].forEach((axis, j) => {
          html += '<tr><td>COM ' + axis + ' (m)</td><td>' + fmt(e(I.com + j), 4) + '</td><td>' + fmt(tv(I.com + j), 4) + '</td></tr>';
        });
        html += '<tr><td>|COM error| (m)</td><td colspan="2">' + fmt(comErr, 4) + '</td></tr>';
        const clipped = [0, 1, 2].some((j) => e(I.semi + j) > 3 * scale) ? ' <small title="drawn at most ' + fmt(3 * scale, 2) + ' m">(clipped)</small>' : '';
        html += '<tr><td>ellipsoid (m)</td><td' + (physical ? '' : ' class="nonphysical" title="mass or inertia not physical"') + '>' + [0, 1, 2].map((j) => fmt(e(I.semi + j), 3)).join(' ') + clipped + '</td><td>' + (t ? [0, 1, 2].map((j) => fmt(t[I.semi + j], 3)).join(' ') : '–') + '</td></tr>';
        if (b.vertices) html += '<tr><td>c1..c4 (kg)</td><td>' + [0, 1, 2, 3].map((j) => fmt(e(I.c + j), 2)).join(' ') + '</td><td>' + (t ? [0, 1, 2, 3].map((j) => fmt(t[I.c + j], 2)).join(' ') : '–') + '</td></tr>';
        html += '</table>';
      });
      box.innerHTML = html;
    }
    function updateClosureTable() {
      if (!sceneData.closures.length) return;
      let html = '<h2>closures</h2><table>';
      sceneData.closures.forEach((c) => {
        html += '<tr><td>' + escapeHtml(c.name) + ' <small>(' + c.kind.replace(/_/g, ' ') + ')</small></td><td>' + (c.frames ? 'gap ' + fmt((c.gap || 0) * 1000, 3) + ' mm' : 'joint space') + '</td></tr>';
      });
      $('closures-panel').innerHTML = html + '</table>';
    }
    function escapeHtml(s) {
      return String(s).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);
    }
    if (data.notes.length) {
      $('notes').innerHTML = '<h2>notes</h2><ul>' + data.notes.map((n) => '<li>' + escapeHtml(n) + '</li>').join('') + '</ul>';
    }

    // ---------------------------------------------------------------- time line marks
    const markerStrip = $('markers');
    function drawMarkers() {
      markerStrip.innerHTML = '';
      const span = times[frames - 1] - times[0] || 1;
      const name = variants[state.variant].name;
      const shown = data.markers.filter((m) => m.variant === null || m.variant === name);
      shown.forEach((m) => {
        const el = document.createElement('div');
        el.className = 'mark ' + m.kind;
        el.style.left = (100 * (m.start_s - times[0]) / span) + '%';
        el.style.width = Math.max(0, 100 * (m.end_s - m.start_s) / span) + '%';
        el.title = m.kind + ' at ' + m.start_s + (m.end_s > m.start_s ? '–' + m.end_s : '') + ' s: ' + m.label;
        el.dataset.kind = m.kind;
        el.addEventListener('click', () => {
          pause();
          seek(m.start_s);
        });
        markerStrip.append(el);
      });
      const panel = $('marks-panel');
      if (!shown.length) {
        panel.innerHTML = '';
        return;
      }
      panel.innerHTML = '<h2>marks</h2><ul></ul>';
      const list = panel.querySelector('ul');
      shown.slice(0, 200).forEach((m) => {
        const li = document.createElement('li');
        li.innerHTML = '<span class="swatch ' + m.kind + '"></span>' + fmt(m.start_s, 3) + ' s: ' + escapeHtml(m.label);
        li.addEventListener('click', () => {
          pause();
          seek(m.start_s);
        });
        list.append(li);
      });
    }

    // ---------------------------------------------------------------- plot
    const plotCanvas = $('plot');
    let plotCache = null;
    const plotTracks = new Map();
    function tracksOf(variant, joint, motor) {
      const key = variant + '/' + joint + '/' + motor;
      if (!plotTracks.has(key)) {
        const v = variants[variant];
        const d = (t) => (t ? { value: decode(t.value), min: decode(t.min), max: decode(t.max) } : null);
        const m = motor >= 0 ? v.torques[motor] : null;
        plotTracks.set(key, { error: d(v.errors[joint]), torque: m && d(m.u), feedback: m && d(m.u_b), coordinate: data.coordinates[data.controlled[joint]], motor: m ? m.motor : null });
      }
      return plotTracks.get(key);
    }
    function unitsOf(coordinate, motor) {
      const kind = (name) => {
        const b = sceneData.bodies.find((x) => x.joint.name === name && x.joint.coordinate !== null);
        return b ? b.joint.kind : 'revolute';
      };
      return [kind(coordinate) === 'prismatic' ? 'm' : 'rad', motor && kind(motor) === 'prismatic' ? 'N' : 'N m'];
    }
    function drawPlotBase(width, height) {
      const c = document.createElement('canvas');
      c.width = width;
      c.height = height;
      const g = c.getContext('2d');
      const dpr = width / plotCanvas.clientWidth || 1;
      g.scale(dpr, dpr);
      const w = width / dpr;
      const h = height / dpr;
      const tr = tracksOf(state.variant, state.joint, state.motor);
      const units = unitsOf(tr.coordinate, tr.motor);
      const left = 64;
      const right = 10;
      const panels = [
        { title: 'tracking error ε = q − r of ' + tr.coordinate + ' (' + units[0] + ')', series: [[tr.error, '#1f5fa8']], y0: 16, y1: h / 2 - 6 },
        { title: tr.motor ? 'command of motor ' + tr.motor + ': u (dark), its feedback part u_b (light) (' + units[1] + ')' : 'no motor selected', series: tr.torque ? [[tr.feedback, '#e4a52e'], [tr.torque, '#7a3b10']] : [], y0: h / 2 + 12, y1: h - 18 },
      ];
      const t0 = times[0];
      const t1 = times[frames - 1];
      const x = (t) => left + ((t - t0) / (t1 - t0 || 1)) * (w - left - right);
      g.font = '11px system-ui, sans-serif';
      panels.forEach((p) => {
        let lo = Infinity;
        let hi = -Infinity;
        p.series.forEach(([s]) => {
          for (let k = 0; k < frames; k++) {
            if (Number.isFinite(s.min[k])) lo = Math.min(lo, s.min[k]);
            if (Number.isFinite(s.max[k])) hi = Math.max(hi, s.max[k]);
          }
        });
        if (!(hi >= lo)) {
          lo = -1;
          hi = 1;
        }
        if (hi === lo) {
          lo -= 1;
          hi += 1;
        }
        const pad = 0.05 * (hi - lo);
        lo -= pad;
        hi += pad;
        const y = (v) => p.y1 - ((v - lo) / (hi - lo)) * (p.y1 - p.y0);
        g.strokeStyle = '#dde3e8';
        g.strokeRect(left, p.y0, w - left - right, p.y1 - p.y0);
        if (lo < 0 && hi > 0) {
          g.beginPath();
          g.moveTo(left, y(0));
          g.lineTo(w - right, y(0));
          g.stroke();
        }
        g.fillStyle = '#556';
        g.textAlign = 'right';
        g.fillText(hi.toPrecision(3), left - 4, p.y0 + 9);
        g.fillText(lo.toPrecision(3), left - 4, p.y1);
        g.textAlign = 'left';
        g.fillText(p.title, left, p.y0 - 4);
        p.series.forEach(([s, color]) => {
          g.fillStyle = color + '40';
          g.beginPath();
          let open = false;
          const close = (k) => {
            for (let j = k; j >= 0 && Number.isFinite(s.min[j]); j--) g.lineTo(x(times[j]), y(s.min[j]));
          };
          for (let k = 0; k < frames; k++) {
            if (Number.isFinite(s.max[k])) {
              if (!open) g.moveTo(x(times[k]), y(s.max[k]));
              else g.lineTo(x(times[k]), y(s.max[k]));
              open = true;
            } else if (open) {
              close(k - 1);
              open = false;
            }
          }
          if (open) close(frames - 1);
          g.fill();
          g.strokeStyle = color;
          g.lineWidth = 1;
          g.beginPath();
          open = false;
          for (let k = 0; k < frames; k++) {
            const v = s.value[k];
            if (!Number.isFinite(v)) {
              open = false;
              continue;
            }
            if (!open) g.moveTo(x(times[k]), y(v));
            else g.lineTo(x(times[k]), y(v));
            open = true;
          }
          g.stroke();
        });
      });
      g.fillStyle = '#556';
      g.textAlign = 'center';
      const step = niceStep((t1 - t0) / 8);
      for (let t = Math.ceil(t0 / step) * step; t <= t1 + 1e-9; t += step) g.fillText(String(+t.toFixed(6)) + ' s', x(t), h - 4);
      return { canvas: c, x };
    }
    function niceStep(raw) {
      const p = Math.pow(10, Math.floor(Math.log10(raw || 1)));
      const f = raw / p;
      return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
    }
    function drawPlot() {
      const dpr = Math.min(window.devicePixelRatio || 1, 2);
      const width = Math.max(1, Math.round(plotCanvas.clientWidth * dpr));
      const height = Math.max(1, Math.round(plotCanvas.clientHeight * dpr));
      if (plotCanvas.width !== width || plotCanvas.height !== height) {
        plotCanvas.width = width;
        plotCanvas.height = height;
        plotCache = null;
      }
      if (!plotCache) plotCache = drawPlotBase(width, height);
      const g = plotCanvas.getContext('2d');
      g.setTransform(1, 0, 0, 1, 0, 0);
      g.clearRect(0, 0, width, height);
      g.drawImage(plotCache.canvas, 0, 0);
      g.scale(dpr, dpr);
      const cx = plotCache.x(state.t);
      g.strokeStyle = '#c62828';
      g.lineWidth = 1.5;
      g.beginPath();
      g.moveTo(cx, 0);
      g.lineTo(cx, height / dpr - 14);
      g.stroke();
    }
    function plotSeek(event) {
      if (!plotCache) return;
      const rect = plotCanvas.getBoundingClientRect();
      const px = event.clientX - rect.left;
      const t0 = times[0];
      const t1 = times[frames - 1];
      const x0 = plotCache.x(t0);
      const x1 = plotCache.x(t1);
      pause();
      seek(t0 + ((px - x0) / (x1 - x0)) * (t1 - t0));
    }
    plotCanvas.addEventListener('pointerdown', (e) => {
      plotCanvas.setPointerCapture(e.pointerId);
      plotSeek(e);
    });
    plotCanvas.addEventListener('pointermove', (e) => {
      if (e.buttons) plotSeek(e);
    });

    // ---------------------------------------------------------------- transport
    const playButton = $('play');
    const speedSelect = $('speed');
    function play() {
      if (state.t >= times[frames - 1]) state.t = times[0];
      state.playing = true;
      state.lastWall = performance.now();
      playButton.textContent = '❚❚';
      playButton.setAttribute('aria-label', 'pause');
      requestRender();
    }
    function pause() {
      state.playing = false;
      playButton.textContent = '▶';
      playButton.setAttribute('aria-label', 'play');
    }
    playButton.addEventListener('click', () => (state.playing ? pause() : play()));
    speedSelect.addEventListener('change', () => (state.speed = Number(speedSelect.value)));
    window.addEventListener('keydown', (e) => {
      if (e.target instanceof HTMLSelectElement || e.target instanceof HTMLInputElement && e.target.type !== 'range') return;
      if (e.key === ' ') {
        e.preventDefault();
        state.playing ? pause() : play();
      } else if (e.key === 'ArrowRight' || e.key === 'ArrowLeft') {
        e.preventDefault();
        pause();
        const k = frameAt(state.t) + (e.key === 'ArrowRight' ? 1 : -1);
        seek(times[Math.min(Math.max(k, 0), frames - 1)]);
      }
    });

    // Hover: names of what is under the pointer; click on a body selects its joint.
    const tooltip = $('tooltip');
    const raycaster = new THREE.Raycaster();
    const pointer = new THREE.Vector2();
    function pick(event) {
      const rect = canvas.getBoundingClientRect();
      pointer.set(((event.clientX - rect.left) / rect.width) * 2 - 1, -((event.clientY - rect.top) / rect.height) * 2 + 1);
      raycaster.setFromCamera(pointer, camera);
      const hit = raycaster.intersectObject(plant.root, true).find((h) => h.object.visible && h.object.userData.kind);
      if (!hit) return null;
      let o = hit.object;
      const what = o.userData;
      while (o && o.userData.kind !== 'body') o = o.parent;
      return { what, body: o ? o.userData : null, x: event.clientX - rect.left, y: event.clientY - rect.top };
    }
    canvas.addEventListener('pointermove', (e) => {
      const p = e.buttons ? null : pick(e);
      if (!p) {
        tooltip.style.display = 'none';
        return;
      }
      tooltip.textContent = (p.body ? p.body.name + ': ' : '') + p.what.kind.replace(/-/g, ' ') + (p.what.name ? ' ' + p.what.name : '');
      tooltip.style.left = p.x + 12 + 'px';
      tooltip.style.top = p.y + 8 + 'px';
      tooltip.style.display = 'block';
    });
    canvas.addEventListener('dblclick', (e) => {
      const p = pick(e);
      if (!p || !p.body || p.body.coordinate === null) return;
      const j = data.controlled.indexOf(p.body.coordinate);
      if (j >= 0) {
        jointSelect.value = String(j);
        jointSelect.dispatchEvent(new Event('change'));
      }
    });

    // ---------------------------------------------------------------- render loop
    let renderPending = false;
    function requestRender() {
      if (!renderPending) {
        renderPending = true;
        requestAnimationFrame(frame);
      }
    }
    function resize() {
      const view = canvas.parentElement;
      const w = Math.max(1, view.clientWidth);
      const h = Math.max(1, view.clientHeight);
      const size = renderer.getSize(new THREE.Vector2());
      if (size.x !== w || size.y !== h) {
        renderer.setSize(w, h, false);
        camera.aspect = w / h;
        camera.updateProjectionMatrix();
      }
    }
    function frame(now) {
      renderPending = false;
      if (state.playing) {
        const dt = Math.min(0.25, (now - state.lastWall) / 1000);
        state.lastWall = now;
        let t = state.t + dt * state.speed;
        if (t >= times[frames - 1]) {
          t = times[frames - 1];
          pause();
        }
        state.t = t;
        update();
      }
      resize();
      controls.update();
      sun.position.copy(camera.position);
      renderer.render(scene, camera);
      drawPlot();
      if (!api.firstFrameMs) {
        api.firstFrameMs = performance.now();
        api.timings.first_frame = api.firstFrameMs;
        api.ready = true;
      }
      if (state.playing) requestRender();
    }
    new ResizeObserver(() => {
      plotCache = null;
      requestRender();
    }).observe(document.getElementById('layout'));

    // ---------------------------------------------------------------- camera fit, start
    update();
    applyLayers();
    const box = new THREE.Box3();
    plant.root.traverse((o) => {
      if (o.userData.kind === 'shape' || o.userData.kind === 'frame') box.expandByObject(o);
    });
    const centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, scale);
    const side = Math.abs(up.x) < 0.9 ? new THREE.Vector3(1, 0, 0) : new THREE.Vector3(0, 1, 0);
    side.addScaledVector(up, -side.dot(up)).normalize();
    const across = new THREE.Vector3().crossVectors(up, side);
    const direction = side.multiplyScalar(0.8).addScaledVector(across, -0.45).addScaledVector(up, 0.35).normalize();
    controls.target.copy(centre);
    camera.position.copy(centre).addScaledVector(direction, radius * 2.6);
    camera.lookAt(centre);
    drawMarkers();
    Object.assign(api, {
      scene, camera, renderer, plant: plant.root, data, times,
      seek, play, pause,
      time: () => state.t,
      setVariant(i) {
        variantSelect.value = String(i);
        variantSelect.dispatchEvent(new Event('change'));
      },
      setJoint(i) {
        jointSelect.value = String(i);
        jointSelect.dispatchEvent(new Event('change'));
      },
      setMotor(i) {
        motorSelect.value = String(i);
        motorSelect.dispatchEvent(new Event('change'));
      },
      layers,
    });
    api.timings.scene = performance.now();
    requestRender();
  }
})();
