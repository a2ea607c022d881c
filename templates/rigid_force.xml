		<rigid_load name="$name" type="rigid_force">
			<rb>$rb</rb>
			<dof>$dof</dof>
			<value>$value</value>
			<load_type>TARGET</load_type>
			<relative>0</relative>
		</rigid_load>
