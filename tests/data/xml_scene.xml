<!-- A minimal Mitsuba 3 scene as Blender's Mitsuba add-on would export it: one red sphere under a sky. -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>
    <emitter type="constant">
        <rgb name="radiance" value="0.4, 0.5, 0.7"/>
    </emitter>
    <shape type="sphere">
        <point name="center" x="5" y="1" z="5"/>
        <float name="radius" value="1"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.9, 0.1, 0.1"/>
        </bsdf>
    </shape>
</scene>
