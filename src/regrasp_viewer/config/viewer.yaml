# Parameters of the regrasp_viewer live view (viewer_node): a web page served on host:port.
regrasp_viewer:
  ros__parameters:
    # address the web server listens on (0.0.0.0 = every interface)
    host: 127.0.0.1
    # TCP port of the web page (http://host:port)
    port: 8080
    # Hz (wall clock); robot pose updates sent to the browser at most this often
    robot_rate: 10.0
    # triangles of the robot's meshes sent to the browser in all (each mesh decimated in
    # proportion to its size; 0 = the full meshes, ~205k for TALOS): a browser without a GPU
    # draws every frame in software
    robot_max_triangles: 60000
    # directory where the decimated robot meshes are kept between starts (empty:
    # $XDG_CACHE_HOME/regrasp/display_meshes, else ~/.cache/...; 'none' = decimate at every start)
    mesh_cache_dir: ""
    # scheduling niceness of the viewer's threads (0 = as the other nodes, 19 = the lowest): on
    # a busy machine the session's nodes get the CPU first and the page updates later
    niceness: 10
    # whether the robot casts shadows on the page (a shadow map draws the scene once more per frame)
    shadows: false
    # m; drawn size of the model's points
    model_point_size: 0.004
    # m; drawn size of the current view's points
    view_point_size: 0.003
    # points of the current view drawn at most (evenly subsampled)
    max_view_points: 20000
    # m, base_link; where a new browser tab's camera starts
    camera_position: [1.5, -1.1, 0.7]
    # m, base_link; the point it looks at
    camera_look_at: [0.3, 0.0, 0.0]
    # initial state of the page's 'robot' checkbox
    show_robot: true
    # initial state of the page's 'model' checkbox
    show_model: true
    # initial state of the page's 'current view' checkbox
    show_view_cloud: true
    # initial state of the page's 'views and grasps' checkbox
    show_markers: true
    # whether the object frame's axes (5 cm) are drawn
    show_object_axes: true
