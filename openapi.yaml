openapi: 3.1.0
info:
  title: UniGrasp
  description: 'Grasps for any robot hand from its URDF or MJCF: register a hand once, send object point

    clouds, get contact points, a hand pose and joint values checked by inverse kinematics. Units are
    metres

    and radians; points are in the client''s frame and every pose returned is in that frame; quaternions
    are

    [x, y, z, w]. Every error is application/problem+json with a detail that says what to fix.'
  version: 0.1.0
paths:
  /v1/hands:
    get:
      tags:
      - hands
      summary: The hands registered with this key
      operationId: list_hands_v1_hands_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/HandList'
        '400':
          description: Bad Request
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: Unauthorized
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: Not Found
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: Request Entity Too Large
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '415':
          description: Unsupported Media Type
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Unprocessable Entity
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '503':
          description: Service Unavailable
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
    post:
      tags:
      - hands
      summary: Register a hand (201 new, 200 already registered)
      operationId: register_hand_v1_hands_post
      requestBody:
        content:
          multipart/form-data:
            schema:
              properties:
                file:
                  type: string
                  format: binary
                  description: a .urdf or MJCF .xml file, or a .zip / .tar.gz with exactly one such file
                    and the meshes it references
                options:
                  type: string
                  contentMediaType: application/json
                  contentSchema:
                    $ref: '#/components/schemas/HandOptions'
                  description: 'JSON text: HandOptions'
              type: object
              required:
              - file
        required: true
      responses:
        '201':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Hand'
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Hand'
        '400':
          description: Bad Request
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: Unauthorized
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: Not Found
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: Request Entity Too Large
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '415':
          description: Unsupported Media Type
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Unprocessable Entity
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
        '503':
          description: Service Unavailable
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/hands/{hand_id}:
    get:
      tags:
      - hands
      summary: One hand
      operationId: get_hand_v1_hands__hand_id__get
      parameters:
      - name: hand_id
        in: path
        required: true
        schema:
          type: string
          title: Hand Id
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Hand'
        '400':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Bad Request
        '401':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Unauthorized
        '404':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Not Found
        '413':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Request Entity Too Large
        '415':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Unsupported Media Type
        '422':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Unprocessable Entity
        '503':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Service Unavailable
    delete:
      tags:
      - hands
      summary: Delete a hand
      operationId: delete_hand_v1_hands__hand_id__delete
      parameters:
      - name: hand_id
        in: path
        required: true
        schema:
          type: string
          title: Hand Id
      responses:
        '204':
          description: Successful Response
        '400':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Bad Request
        '401':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Unauthorized
        '404':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Not Found
        '413':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Request Entity Too Large
        '415':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Unsupported Media Type
        '422':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Unprocessable Entity
        '503':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Service Unavailable
  /v1/hands/{hand_id}/grasps:
    post:
      tags:
      - grasps
      summary: Ranked, IK-verified grasps for one object cloud
      operationId: grasps_v1_hands__hand_id__grasps_post
      parameters:
      - name: hand_id
        in: path
        required: true
        schema:
          type: string
          title: Hand Id
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/GraspResponse'
        '409':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Conflict
        '400':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Bad Request
        '401':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Unauthorized
        '404':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Not Found
        '413':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Request Entity Too Large
        '415':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Unsupported Media Type
        '422':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Unprocessable Entity
        '503':
          content:
            application/problem+json: {}
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Service Unavailable
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/GraspRequest'
          multipart/form-data:
            schema:
              type: object
              required:
              - cloud
              properties:
                cloud:
                  type: string
                  format: binary
                  description: .ply, .pcd, .npy or .xyz
                params:
                  type: string
                  contentMediaType: application/json
                  contentSchema:
                    $ref: '#/components/schemas/GraspParams'
                  description: 'JSON text: GraspParams (the JSON body without points and normals)'
  /healthz:
    get:
      tags:
      - service
      summary: 'Liveness: the process serves (no model work)'
      operationId: healthz_healthz_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
  /readyz:
    get:
      tags:
      - service
      summary: 'Readiness: the hand store answers and the shipped models are loaded'
      operationId: readyz_readyz_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Ready'
        '503':
          description: Service Unavailable
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Ready'
  /metrics:
    get:
      tags:
      - service
      summary: Prometheus metrics
      operationId: metrics_metrics_get
      responses:
        '200':
          description: Successful Response
          content:
            text/plain: {}
  /v1/models:
    get:
      tags:
      - service
      summary: The model manifest and the methods this deployment serves
      operationId: models_v1_models_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                additionalProperties: true
                type: object
                title: Response Models V1 Models Get
components:
  schemas:
    Contact:
      properties:
        finger:
          type: string
          title: Finger
        index:
          type: integer
          title: Index
          description: index into the points as sent
        point:
          prefixItems:
          - type: number
          - type: number
          - type: number
          type: array
          maxItems: 3
          minItems: 3
          title: Point
        normal:
          prefixItems:
          - type: number
          - type: number
          - type: number
          type: array
          maxItems: 3
          minItems: 3
          title: Normal
        pad_offset:
          anyOf:
          - prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
            maxItems: 3
            minItems: 3
          - type: 'null'
          title: Pad Offset
          description: 'the point of the finger''s tip link, in that link''s frame, that touches the contact:
            its contact frame offset, the distal end of the same pad (a low object near a table is taken
            with the pads'' ends), or on a round tip or a pad''s end edge the point that touches with
            the pad rolled towards the fingertip''s end; null when ik is false'
      type: object
      required:
      - finger
      - index
      - point
      - normal
      title: Contact
    ContactFrame:
      additionalProperties: false
      properties:
        offset:
          description: contact point on the tip link, in its frame (m)
          maxItems: 3
          minItems: 3
          prefixItems:
          - type: number
          - type: number
          - type: number
          title: Offset
          type: array
        normal:
          description: outward pad normal in the tip link frame
          maxItems: 3
          minItems: 3
          prefixItems:
          - type: number
          - type: number
          - type: number
          title: Normal
          type: array
      required:
      - offset
      - normal
      title: ContactFrame
      type: object
    EmbeddingOut:
      properties:
        dim:
          type: integer
          title: Dim
        configurations:
          type: integer
          title: Configurations
        ms:
          type: number
          title: Ms
      type: object
      required:
      - dim
      - configurations
      - ms
      title: EmbeddingOut
    FingerOut:
      properties:
        name:
          type: string
          title: Name
        tip_link:
          type: string
          title: Tip Link
        joints:
          items:
            type: string
          type: array
          title: Joints
      type: object
      required:
      - name
      - tip_link
      - joints
      title: FingerOut
    GraspOut:
      properties:
        rank:
          type: integer
          title: Rank
        score:
          type: number
          title: Score
        quality:
          type: number
          title: Quality
          description: force-closure quality Q
        contacts:
          items:
            $ref: '#/components/schemas/Contact'
          type: array
          title: Contacts
        hand_pose:
          anyOf:
          - $ref: '#/components/schemas/Pose'
          - type: 'null'
          description: hand root pose in the cloud's frame; null when ik is false
        joint_positions:
          anyOf:
          - additionalProperties:
              type: number
            type: object
          - type: 'null'
          title: Joint Positions
          description: every non-fixed joint, mimic included
        approach:
          anyOf:
          - prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
            maxItems: 3
            minItems: 3
          - type: 'null'
          title: Approach
          description: unit direction the hand moves in to close
        ik_error_mm:
          anyOf:
          - type: number
          - type: 'null'
          title: Ik Error Mm
        source:
          anyOf:
          - type: string
            enum:
            - pssn
            - baseline
          - type: 'null'
          title: Source
          description: 'which ranker proposed this set: with method pssn, the network''s sets come first
            and, when they run out before top_k grasps are found and time is left, the baseline''s (scores
            stay non-increasing down the list)'
      type: object
      required:
      - rank
      - score
      - quality
      - contacts
      - hand_pose
      - joint_positions
      - approach
      - ik_error_mm
      title: GraspOut
    GraspParams:
      additionalProperties: false
      description: Everything of a grasp request but the cloud (the ``params`` field when the cloud is
        a file).
      properties:
        top_k:
          default: 10
          maximum: 100
          minimum: 1
          title: Top K
          type: integer
        method:
          anyOf:
          - enum:
            - pssn
            - baseline
            type: string
          - type: 'null'
          default: null
          description: 'pssn (the network) or baseline (the analytic planner); default: pssn when the
            deployment has the network, else baseline'
          title: Method
        ik:
          default: true
          description: 'false: the ranked contact sets without IK (no pose, no joints)'
          title: Ik
          type: boolean
        timeout_ms:
          anyOf:
          - maximum: 60000
            minimum: 1
            type: integer
          - type: 'null'
          default: null
          description: time budget, counted from arrival
          title: Timeout Ms
        support_plane:
          anyOf:
          - $ref: '#/components/schemas/SupportPlane'
          - type: 'null'
          default: null
        seed:
          default: 0
          maximum: 2147483647
          minimum: 0
          title: Seed
          type: integer
      title: GraspParams
      type: object
    GraspRequest:
      additionalProperties: false
      properties:
        top_k:
          default: 10
          maximum: 100
          minimum: 1
          title: Top K
          type: integer
        method:
          anyOf:
          - enum:
            - pssn
            - baseline
            type: string
          - type: 'null'
          default: null
          description: 'pssn (the network) or baseline (the analytic planner); default: pssn when the
            deployment has the network, else baseline'
          title: Method
        ik:
          default: true
          description: 'false: the ranked contact sets without IK (no pose, no joints)'
          title: Ik
          type: boolean
        timeout_ms:
          anyOf:
          - maximum: 60000
            minimum: 1
            type: integer
          - type: 'null'
          default: null
          description: time budget, counted from arrival
          title: Timeout Ms
        support_plane:
          anyOf:
          - $ref: '#/components/schemas/SupportPlane'
          - type: 'null'
          default: null
        seed:
          default: 0
          maximum: 2147483647
          minimum: 0
          title: Seed
          type: integer
        points:
          description: (N, 3), 64 <= N <= UNIGRASP_MAX_POINTS, metres
          items:
            items:
              type: number
            type: array
          title: Points
          type: array
        normals:
          anyOf:
          - items:
              items:
                type: number
              type: array
            type: array
          - type: 'null'
          default: null
          description: (N, 3) outward; estimated when absent
          title: Normals
      required:
      - points
      title: GraspRequest
      type: object
    GraspResponse:
      properties:
        hand_id:
          type: string
          title: Hand Id
        model:
          $ref: '#/components/schemas/ModelRef'
        grasps:
          items:
            $ref: '#/components/schemas/GraspOut'
          type: array
          title: Grasps
        candidates_evaluated:
          type: integer
          title: Candidates Evaluated
          description: sets the verifier checked
        stats:
          $ref: '#/components/schemas/Stats'
        timing_ms:
          $ref: '#/components/schemas/Timing'
      type: object
      required:
      - hand_id
      - model
      - grasps
      - candidates_evaluated
      - stats
      - timing_ms
      title: GraspResponse
    Hand:
      properties:
        id:
          type: string
          title: Id
          description: derived from the uploaded bytes and the options
        name:
          type: string
          title: Name
        format:
          type: string
          enum:
          - urdf
          - mjcf
          title: Format
        dof:
          type: integer
          title: Dof
          description: independent joints
        n_fingers:
          type: integer
          title: N Fingers
        fingers:
          items:
            $ref: '#/components/schemas/FingerOut'
          type: array
          title: Fingers
        joints:
          items:
            $ref: '#/components/schemas/JointOut'
          type: array
          title: Joints
          description: every movable joint, mimic followers included
        embedding:
          anyOf:
          - $ref: '#/components/schemas/EmbeddingOut'
          - type: 'null'
          description: null while the deployment has no gripper encoder
        warnings:
          items:
            type: string
          type: array
          title: Warnings
          description: what the loader fixed or ignored in the description
        created_at:
          type: string
          title: Created At
          description: ISO 8601, UTC
      type: object
      required:
      - id
      - name
      - format
      - dof
      - n_fingers
      - fingers
      - joints
      - embedding
      - created_at
      title: Hand
    HandList:
      properties:
        hands:
          items:
            $ref: '#/components/schemas/Hand'
          type: array
          title: Hands
      type: object
      required:
      - hands
      title: HandList
    HandOptions:
      additionalProperties: false
      description: The ``options`` field of POST /v1/hands (JSON text).
      properties:
        name:
          anyOf:
          - maxLength: 128
            type: string
          - type: 'null'
          default: null
          description: 'display name (default: the file''s stem)'
          title: Name
        fingers:
          anyOf:
          - items:
              type: string
            maxItems: 5
            minItems: 2
            type: array
          - type: 'null'
          default: null
          description: contact fingertip links, in contact order
          title: Fingers
        root_link:
          anyOf:
          - maxLength: 256
            type: string
          - type: 'null'
          default: null
          description: cut the hand out of an arm at this link
          title: Root Link
        contact_frames:
          additionalProperties:
            $ref: '#/components/schemas/ContactFrame'
          description: 'per tip link: contact point and pad normal'
          title: Contact Frames
          type: object
      title: HandOptions
      type: object
    Health:
      properties:
        status:
          type: string
          const: ok
          title: Status
      type: object
      required:
      - status
      title: Health
    JointOut:
      properties:
        name:
          type: string
          title: Name
        type:
          type: string
          title: Type
        lower:
          type: number
          title: Lower
        upper:
          type: number
          title: Upper
        mimic:
          anyOf:
          - $ref: '#/components/schemas/MimicOut'
          - type: 'null'
      type: object
      required:
      - name
      - type
      - lower
      - upper
      - mimic
      title: JointOut
    MimicOut:
      properties:
        joint:
          type: string
          title: Joint
        multiplier:
          type: number
          title: Multiplier
        offset:
          type: number
          title: Offset
      type: object
      required:
      - joint
      - multiplier
      - offset
      title: MimicOut
    ModelRef:
      properties:
        name:
          type: string
          title: Name
        version:
          type: string
          title: Version
      type: object
      required:
      - name
      - version
      title: ModelRef
    Pose:
      properties:
        position:
          prefixItems:
          - type: number
          - type: number
          - type: number
          type: array
          maxItems: 3
          minItems: 3
          title: Position
        orientation:
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          type: array
          maxItems: 4
          minItems: 4
          title: Orientation
          description: quaternion [x, y, z, w]
      type: object
      required:
      - position
      - orientation
      title: Pose
    Problem:
      properties:
        type:
          type: string
          title: Type
        title:
          type: string
          title: Title
        status:
          type: integer
          title: Status
        detail:
          type: string
          title: Detail
      type: object
      required:
      - type
      - title
      - status
      - detail
      title: Problem
    Ready:
      properties:
        status:
          type: string
          enum:
          - ready
          - not ready
          title: Status
        store:
          type: string
          title: Store
        models:
          items:
            type: string
          type: array
          title: Models
        methods:
          items:
            type: string
          type: array
          title: Methods
        reasons:
          items:
            type: string
          type: array
          title: Reasons
      type: object
      required:
      - status
      - store
      - models
      - methods
      title: Ready
    Stats:
      properties:
        candidates:
          type: integer
          title: Candidates
          description: ranked contact sets
        force_closure:
          type: integer
          title: Force Closure
          description: of them, in force closure
        ik_solved:
          type: integer
          title: Ik Solved
          description: of those verified, IK solved
        collision_free:
          type: integer
          title: Collision Free
          description: of those, collision free (valid)
        timed_out:
          type: boolean
          title: Timed Out
          description: the time budget ran out before top_k were found
      type: object
      required:
      - candidates
      - force_closure
      - ik_solved
      - collision_free
      - timed_out
      title: Stats
    SupportPlane:
      additionalProperties: false
      properties:
        normal:
          description: plane normal, pointing to the side the hand stays on
          maxItems: 3
          minItems: 3
          prefixItems:
          - type: number
          - type: number
          - type: number
          title: Normal
          type: array
        offset:
          default: 0.0
          description: 'plane: normal . x = offset'
          title: Offset
          type: number
      required:
      - normal
      title: SupportPlane
      type: object
    Timing:
      properties:
        preprocess:
          type: number
          title: Preprocess
        network:
          type: number
          title: Network
          description: 'ranking: the network, or the analytic ranker for method=baseline'
        ik:
          type: number
          title: Ik
          description: 'verification: IK, collision and force closure in rank order'
        total:
          type: number
          title: Total
      type: object
      required:
      - preprocess
      - network
      - ik
      - total
      title: Timing
