		<rigid_bc name="$name" type="rigid_displacement">
			<rb>$rb</rb>
			<dof>$dof</dof>
			<value lc="$lc">$value</value>
			<relative>0</relative>
		</rigid_bc>
