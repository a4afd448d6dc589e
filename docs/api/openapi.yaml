openapi: 3.0.3
info:
  title: kr210ctl control plane
  version: "1"
  description: |
    The HTTP + WebSocket API of `kr210ctl serve` (README "Drive it from outside"). All bodies
    are JSON, SI units (radians, metres, seconds), speed in percent (1..100). Errors are 4xx/5xx
    with {"error": "text"}. Every request passes one gate first (docs/control-plane.md): a
    path or header that is not UTF-8 or a missing Host gets 400, a Host that is not a name of the
    server 421, an Origin other than the server's own or an `--allow-origin` one (and
    `Sec-Fetch-Site: cross-site`) 403, any method but GET/HEAD/OPTIONS without `Content-Type:
    application/json` 415. Under `--auth local` (default) a loopback peer needs no token; any
    other peer (every peer under `--auth always`) sends `Authorization: Bearer <token>` (the
    token file of the serve host; `?token=` only on GET and the WebSocket handshake), else 401.
    Bodies above the limit (serve --max-body, default 65536 bytes) get 413, nested deeper than
    64 levels or malformed 400, an unknown path 404, a wrong method 405, a job beyond the 64
    queued 429. Moves, gripper actions and pick-and-place are jobs run in order; their ids are
    returned with 202 and their results are under /api/v1/jobs. tests/server checks that the
    paths and methods here are exactly the server's routes.
  license:
    name: see the LICENSE file of the repository
servers:
  - url: http://127.0.0.1:8210
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error: {type: string}
    Ok:
      type: object
      required: [ok]
      properties:
        ok: {type: boolean}
    JobId:
      type: object
      required: [job]
      properties:
        job: {type: integer}
    Vec3:
      type: array
      items: {type: number}
      minItems: 3
      maxItems: 3
    Vec6:
      type: array
      items: {type: number}
      minItems: 6
      maxItems: 6
    Pose:
      type: object
      required: [xyz, rpy]
      properties:
        xyz: {$ref: '#/components/schemas/Vec3'}
        rpy: {$ref: '#/components/schemas/Vec3'}
    Fault:
      type: object
      nullable: true
      properties:
        reason: {type: string, description: "control's FaultReason, e.g. following_error, collision"}
        joint: {type: integer, description: "0-based, -1 when not joint specific"}
        value: {type: number}
        limit: {type: number}
        message: {type: string}
        part: {type: string, description: "collision: the robot part"}
        obstacle: {type: string, description: "collision: what it hit"}
        cycle: {type: integer}
        t_s: {type: number}
    Status:
      type: object
      required: [api, backend, enabled, safety, phase, motion, joints, tcp, gripper, fault, job, cycle, t_s]
      properties:
        api: {type: integer, enum: [1]}
        backend: {type: string}
        enabled: {type: boolean}
        safety: {type: string, enum: [ok, stopping, fault]}
        phase: {type: string}
        motion: {type: string, enum: [idle, sequence, trajectory, stopping, holding, streaming]}
        joints:
          type: object
          properties:
            position: {$ref: '#/components/schemas/Vec6'}
            velocity: {$ref: '#/components/schemas/Vec6'}
        command:
          type: object
          description: the last command written (extension)
          properties:
            position: {$ref: '#/components/schemas/Vec6'}
            velocity: {$ref: '#/components/schemas/Vec6'}
        tcp: {$ref: '#/components/schemas/Pose'}
        gripper:
          type: object
          properties:
            width: {type: number}
            closed: {type: boolean}
            holding: {type: boolean}
            force: {type: number}
        fault: {$ref: '#/components/schemas/Fault'}
        recovering:
          type: object
          nullable: true
          description: >-
            after an acknowledged collision, until the arm is clear of the scene by the clearance
            again (docs/scene_check.md): only moves that increase the clearance run, at most at
            speed_pct; null otherwise
          properties:
            link: {type: string, description: "the robot part closest to the scene, e.g. finger_left"}
            object: {type: string, description: "what it is closest to, e.g. shelf.board_2"}
            clearance_m: {type: number, description: "its signed distance (negative: penetration)"}
            required_m: {type: number, description: "the clearance to reach (scene.yaml task.clearance)"}
            speed_pct: {type: number, description: "speed cap of moves and jogs [%]"}
        job: {type: integer, nullable: true, description: the running job}
        jog:
          type: object
          properties:
            active: {type: boolean}
            stops: {type: integer, description: "jogs stopped short of the scene so far (docs/scene_check.md)"}
            last_stop:
              type: object
              nullable: true
              description: the pair the last of them would have brought within the clearance
              properties:
                link: {type: string}
                object: {type: string}
        ground_truth:
          type: object
          nullable: true
          description: backends with ground truth (the simulator) only
          properties:
            object:
              type: object
              properties:
                xyz: {$ref: '#/components/schemas/Vec3'}
                quat_xyzw: {type: array, items: {type: number}}
            in_bin: {type: boolean}
        realtime:
          type: object
          nullable: true
          description: >-
            the real-time plane (serve --rt-listen; null without it): UDP datagram layout v1 in
            README "The real-time plane"
          properties:
            listen: {type: string, description: "the bound ADDR:PORT"}
            peer: {type: string, description: "the one accepted sender, ADDR or ADDR:PORT"}
            mode: {type: string, enum: [waiting, streaming, released, fault]}
            received: {type: integer, description: targets handed to the loop}
            dropped: {type: integer, description: "foreign + oversized + malformed + ring_full"}
            late: {type: integer, description: sequence not newer than the last accepted}
            dropped_foreign: {type: integer}
            dropped_oversized: {type: integer}
            dropped_malformed: {type: integer}
            ring_full: {type: integer}
            queries: {type: integer}
            replies: {type: integer}
            taken: {type: integer, description: targets the loop took}
            rejected: {type: integer, description: "unreachable, out of limits or a joint jump"}
            timeouts: {type: integer, description: stream_timeout faults}
            streams: {type: integer}
            last_sequence: {type: integer}
            timeout_cycles: {type: integer}
            speed: {type: number, description: percent of the joint limits}
        rate_hz: {type: number}
        cycle: {type: integer}
        t_s: {type: number}
    Job:
      type: object
      required: [id, kind, state, result, error]
      properties:
        id: {type: integer}
        kind: {type: string, enum: [move, gripper, pick-place]}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        request: {type: object}
        result: {type: object, nullable: true}
        error: {type: string, nullable: true}
        created_s: {type: number}
        started_s: {type: number, nullable: true}
        finished_s: {type: number, nullable: true}
  responses:
    Ok:
      description: done
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Ok'}
    Accepted:
      description: the job is queued
      content:
        application/json:
          schema: {$ref: '#/components/schemas/JobId'}
    Error:
      description: refused (400 bad input, 401 no token, 409 state conflict, 413 too large)
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
security:
  - bearer: []
paths:
  /api/v1/status:
    get:
      summary: controller state
      responses:
        "200":
          description: the state
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Status'}
        "401": {$ref: '#/components/responses/Error'}
  /api/v1/model:
    get:
      summary: robot and scene geometry, for drawing (the pendant)
      description: |
        {"api":1,"robot":{...},"scene":{...},"phases":[names]}: the layout kr210ctl view embeds
        in the replay page. robot.joints[6] {name, origin [m], axis, lower, upper [rad]},
        robot.gripper_joint.origin, robot.gripper {base_box, finger_box, right_finger_origin,
        left_finger_origin, gap_at_zero [m]}; scene.shelf.boxes [{center, size}], scene.bin
        {center, outer_radius, inner_radius, z_min, height, floor}, scene.cylinder {radius,
        length} (tools/kr210ctl/pendant_page.hpp).
      responses:
        "200":
          description: the geometry
          content:
            application/json:
              schema: {type: object, required: [api, robot, scene]}
        "401": {$ref: '#/components/responses/Error'}
        "404": {$ref: '#/components/responses/Error'}
  /api/v1/enable:
    post:
      summary: bring the loop up (backend activated, drives enabled); idempotent
      responses:
        "200": {$ref: '#/components/responses/Ok'}
        "409": {$ref: '#/components/responses/Error'}
  /api/v1/disable:
    post:
      summary: controlled stop, drives disabled, telemetry finished; queued jobs are cancelled
      responses:
        "200": {$ref: '#/components/responses/Ok'}
        "409": {$ref: '#/components/responses/Error'}
  /api/v1/acknowledge:
    post:
      summary: clear the latched fault (effective once the stop has ended; waits up to 3 s)
      description: answers {"ok":true,"cleared":bool}
      responses:
        "200": {$ref: '#/components/responses/Ok'}
        "409": {$ref: '#/components/responses/Error'}
  /api/v1/stop:
    post:
      summary: stop the motion and the jog, cancel the queued jobs
      description: answers {"ok":true,"cancelled":N}
      responses:
        "200": {$ref: '#/components/responses/Ok'}
        "409": {$ref: '#/components/responses/Error'}
  /api/v1/move:
    post:
      summary: queue a PTP to joints or a pose, or a LIN to a pose
      description: >-
        The planned path is checked against the scene before any motion (docs/scene_check.md): a
        path closer than the clearance fails the job with "refused before any motion: ..." and
        the result {refused, part, obstacle, clearance_m, t_s, percent, duration_s, recovering}.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [type]
              properties:
                type: {type: string, enum: [ptp, lin]}
                joints: {$ref: '#/components/schemas/Vec6'}
                pose: {$ref: '#/components/schemas/Pose'}
                speed: {type: number, minimum: 1, maximum: 100, default: 50}
      responses:
        "202": {$ref: '#/components/responses/Accepted'}
        "400": {$ref: '#/components/responses/Error'}
        "409": {$ref: '#/components/responses/Error'}
  /api/v1/jog:
    post:
      summary: jog one axis or the TCP; stops by itself unless renewed within 200 ms
      description: |
        Percent of the jog limits (100 % = a quarter of each joint's velocity limit, 0.25 m/s,
        0.5 rad/s). Answers {"ok":true,"deadman_s":0.2}. Refused (409) while a job or motion
        runs or a fault is latched.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [mode]
              properties:
                mode: {type: string, enum: [joint, cartesian, stop]}
                axis: {type: integer, minimum: 0, maximum: 5}
                speed: {type: number, minimum: -100, maximum: 100}
                frame: {type: string, enum: [base, tool], default: base}
                linear: {$ref: '#/components/schemas/Vec3'}
                angular: {$ref: '#/components/schemas/Vec3'}
      responses:
        "200": {$ref: '#/components/responses/Ok'}
        "400": {$ref: '#/components/responses/Error'}
        "409": {$ref: '#/components/responses/Error'}
  /api/v1/gripper:
    post:
      summary: queue a gripper open or close (a job; result width and holding)
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [action]
              properties:
                action: {type: string, enum: [open, close]}
      responses:
        "202": {$ref: '#/components/responses/Accepted'}
        "400": {$ref: '#/components/responses/Error'}
        "409": {$ref: '#/components/responses/Error'}
  /api/v1/pick-place:
    post:
      summary: queue a pick-and-place of the cylinder at a target position
      description: |
        Planned with control's plan_pick_place from the current command. The result has
        placed (the simulator's ground truth: at rest inside the bin), placement_measured,
        object_final, cycle_time_s, route; a part not placed makes the job failed.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [target]
              properties:
                target: {$ref: '#/components/schemas/Vec3'}
                speed: {type: number, minimum: 1, maximum: 100, default: 100}
      responses:
        "202": {$ref: '#/components/responses/Accepted'}
        "400": {$ref: '#/components/responses/Error'}
        "409": {$ref: '#/components/responses/Error'}
  /api/v1/jobs:
    get:
      summary: all jobs (the newest 1000), {"jobs":[Job...]}
      responses:
        "200":
          description: the jobs
          content:
            application/json:
              schema:
                type: object
                properties:
                  jobs: {type: array, items: {$ref: '#/components/schemas/Job'}}
  /api/v1/jobs/{id}:
    get:
      summary: one job
      parameters:
        - {name: id, in: path, required: true, schema: {type: integer}}
      responses:
        "200":
          description: the job
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        "404": {$ref: '#/components/responses/Error'}
  /api/v1/stream:
    get:
      summary: "WebSocket: state and events (?rate=HZ, 1 up to the loop rate, default 50)"
      description: |
        Text messages {"type":"state", ...the status document} at the rate, and
        {"type":"event","kind":K,...} as they happen: the controller's events (motion_accepted,
        motion_rejected, phase_changed, step_finished, sequence_done, sequence_failed,
        stop_requested, stopped, fault_latched, fault_acknowledged) and the server's (enabled,
        disabled, job with id, state, result, error). A plain GET gets 400.
      parameters:
        - {name: rate, in: query, required: false, schema: {type: number}}
      responses:
        "101": {description: switching to the WebSocket protocol}
        "400": {$ref: '#/components/responses/Error'}
  /api/v1/debug/fault:
    post:
      summary: test only (serve --debug-api, else 404) - latch a real command fault
      description: |
        The next idle cycle writes a command step beyond joint 1's velocity limit, so the
        controller's supervisor latches command_velocity_limit and stops as for any fault.
      responses:
        "200": {$ref: '#/components/responses/Ok'}
        "404": {$ref: '#/components/responses/Error'}
        "409": {$ref: '#/components/responses/Error'}
