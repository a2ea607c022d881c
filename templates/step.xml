		<step id="$id" name="$name">
$control
$sections
		</step>
