		<load_controller id="$id" name="$name" type="loadcurve">
			<interpolate>LINEAR</interpolate>
			<extend>CONSTANT</extend>
			<points>
$points
			</points>
		</load_controller>
